"""The metrics' signal processing: the jerk filter against its recursion, and its zero phase."""

from __future__ import annotations

import numpy as np

from dct_cosim.metrics import _first_order, _lowpass


def test_the_first_order_filter_is_its_recursion():
    x = np.random.default_rng(1).normal(size=500)
    alpha = 0.06
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, len(x)):
        y[k] = y[k - 1] + alpha * (x[k] - y[k - 1])
    assert np.array_equal(_first_order(x, alpha), y)  # the same arithmetic, bit for bit
    # a unit step from rest: 1 - (1 - alpha)^k
    step = _first_order(np.r_[0.0, np.ones(99)], alpha)
    assert np.allclose(step[1:], 1.0 - (1.0 - alpha) ** np.arange(1, 100), rtol=0, atol=1e-14)


def test_the_lowpass_has_zero_phase_and_unit_gain():
    t = np.arange(0.0, 2.0, 1e-3)
    pulse = np.exp(-(((t - 1.0) / 0.05) ** 2))
    smooth = _lowpass(pulse, 1e-3, 10.0)
    assert abs(int(np.argmax(smooth)) - int(np.argmax(pulse))) <= 1  # the peak stays where it was
    assert smooth.max() < pulse.max()  # and is smoothed
    assert np.allclose(_lowpass(np.full(300, 2.5), 1e-3, 10.0), 2.5, rtol=0, atol=1e-12)  # steady: unchanged


def _short_upshift(folder, extra: str):
    """The short 1-2 upshift with `extra` root keys, written in `folder` (its files named absolutely)."""
    from dct_cosim.scenario import SCENARIO_DIR

    text = (SCENARIO_DIR / "upshift_1_2_short.toml").read_text()
    for name in ("vehicles/focus.toml", "calibration/focus.toml"):
        text = text.replace(f'"{name}"', f'"{SCENARIO_DIR / name}"')
    folder.mkdir(parents=True)
    path = folder / "upshift.toml"
    path.write_text(text.replace("duration_s = 2.0\n", f"duration_s = 2.0\n{extra}\n"))
    return path


def test_a_record_step_coarser_than_the_step_is_said_in_the_metrics_and_bounded_by_the_duration(tmp_path, fmu):
    import pytest

    from dct_cosim.master import run
    from dct_cosim.metrics import compute_metrics
    from dct_cosim.scenario import ScenarioError, load_scenario

    fmu()
    fine_path, coarse_path, long_path = (_short_upshift(tmp_path / name, extra) for name, extra in
                                         (("a", ""), ("b", "record_step_s = 0.1"), ("c", "record_step_s = 3.0")))
    fine = compute_metrics(run(load_scenario(fine_path), progress=False))
    coarse = compute_metrics(run(load_scenario(coarse_path), progress=False))
    assert fine["coarse_samples"] is None and fine["sample_s"] == 0.001
    assert coarse["sample_s"] == pytest.approx(0.1) and "read low" in coarse["coarse_samples"]
    # and why: the shift's jerk from 0.1 s samples is a fraction of the one at every step
    assert coarse["shift_peak_jerk_mps3"] < 0.8 * fine["shift_peak_jerk_mps3"]
    with pytest.raises(ScenarioError, match="record_step_s"):
        load_scenario(long_path)
