"""The metrics' signal processing: the jerk filter against its recursion, and its zero phase."""

from __future__ import annotations

import numpy as np

from dct_cosim.analysis.filters import first_order, lowpass


def test_the_first_order_filter_is_its_recursion():
    x = np.random.default_rng(1).normal(size=500)
    alpha = 0.06
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, len(x)):
        y[k] = y[k - 1] + alpha * (x[k] - y[k - 1])
    assert np.array_equal(first_order(x, alpha), y)  # the same arithmetic, bit for bit
    # a unit step from rest: 1 - (1 - alpha)^k
    step = first_order(np.r_[0.0, np.ones(99)], alpha)
    assert np.allclose(step[1:], 1.0 - (1.0 - alpha) ** np.arange(1, 100), rtol=0, atol=1e-14)


def test_the_lowpass_has_zero_phase_and_unit_gain():
    t = np.arange(0.0, 2.0, 1e-3)
    pulse = np.exp(-(((t - 1.0) / 0.05) ** 2))
    smooth = lowpass(pulse, 1e-3, 10.0)
    assert abs(int(np.argmax(smooth)) - int(np.argmax(pulse))) <= 1  # the peak stays where it was
    assert smooth.max() < pulse.max()  # and is smoothed
    assert np.allclose(lowpass(np.full(300, 2.5), 1e-3, 10.0), 2.5, rtol=0, atol=1e-12)  # steady: unchanged


def _short_upshift(folder, extra: str):
    """The short 1-2 upshift with `extra` root keys, written in `folder` (its files named absolutely)."""
    from dct_cosim.resources import SCENARIO_DIR

    text = (SCENARIO_DIR / "upshift_1_2_short.toml").read_text()
    for name in ("vehicles/focus.toml", "calibration/focus.toml"):
        text = text.replace(f'"{name}"', f'"{SCENARIO_DIR / name}"')
    folder.mkdir(parents=True)
    path = folder / "upshift.toml"
    path.write_text(text.replace("duration_s = 2.0\n", f"duration_s = 2.0\n{extra}\n"))
    return path


def test_a_record_step_coarser_than_the_step_is_said_in_the_metrics_and_bounded_by_the_duration(tmp_path, fmu):
    import pytest

    from dct_cosim.analysis.metrics import compute_metrics
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import ScenarioError, load_scenario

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


def _agree(whole, parts, path="metrics"):
    """The same metrics: equal, floats within 1e-12 of each other's size (sums taken by parts add
    in another order), the rest exactly."""
    import math

    if isinstance(whole, dict):
        assert whole.keys() == parts.keys(), path
        for key in whole:
            _agree(whole[key], parts[key], f"{path}.{key}")
    elif isinstance(whole, list):
        assert len(whole) == len(parts), path
        for k, (a, b) in enumerate(zip(whole, parts, strict=True)):
            _agree(a, b, f"{path}[{k}]")
    elif isinstance(whole, float) and not isinstance(parts, bool):
        assert (math.isnan(whole) and math.isnan(parts)) or abs(whole - parts) <= 1e-12 * max(abs(whole), 1e-300), \
            (path, whole, parts)
    else:
        assert whole == parts, (path, whole, parts)


def test_metrics_read_part_by_part_are_the_whole_runs(monkeypatch, fmu):
    # a drive cycle, a whole drive with its shifts, creep and a standing start on the floored pedal:
    # their metrics read in one part and in parts of 777 samples (the scratch of the jerk filter on
    # disk, the filter turning 100 samples into floats at a time) agree; the jerk by parts is numpy's
    # gradient of the zero-phase filter of the whole signal, bit for bit
    import dataclasses

    from dct_cosim.analysis import filters, metrics
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario
    from dct_cosim.resources import SCENARIO_DIR

    fmu()
    for name, duration in (("wltc3b.toml", 40.0), ("whole_drive.toml", 25.0), ("creep.toml", None),
                           ("cars/acceleration_focus_dps6.toml", 12.0)):
        scenario = load_scenario(SCENARIO_DIR / name)
        if duration is not None:
            scenario = dataclasses.replace(scenario, duration_s=duration)
        result = run(scenario, progress=False)
        whole = metrics.compute_metrics(result)
        acceleration = result.signal("vehicle_acceleration")
        alpha = result.sample_s / (result.sample_s + 1 / (2 * np.pi * filters.JERK_FILTER_HZ))
        expected = np.gradient(first_order(first_order(acceleration, alpha)[::-1], alpha)[::-1], result.sample_s)
        with monkeypatch.context() as patch:
            patch.setattr(filters, "METRIC_ROWS", 777)
            patch.setattr(filters, "FILTER_BLOCK", 100)
            assert np.array_equal(metrics.jerk(result), expected), name
            _agree(whole, metrics.compute_metrics(result), name)
        assert whole["shifts"] or name == "creep.toml", name  # (shift windows were read)
    assert "acceleration" in whole and "cycle" not in whole


def test_the_sample_times_are_the_arrays_they_stand_for():
    from dct_cosim.cosim.recording import SampleTimes

    for times in (SampleTimes(1001, 10, 1e-3), SampleTimes(1001, 10, 1e-3, 10.004), SampleTimes(1, 1, 1e-3),
                  SampleTimes(7, 3, 0.1, 1.9), SampleTimes(30001, 7, 1e-3 / 3, 70.0)):
        array = np.arange(times.regular) * times.every * times.step_s
        if times.last_s is not None:
            array = np.append(array, times.last_s)
        assert np.array_equal(times.array(), array) and len(times) == len(array) and times.last == array[-1]
        assert [times.at(i) for i in range(len(array))] == array.tolist() == [times.at(i - len(array))
                                                                               for i in range(len(array))]
        for start, stop in ((0, 1), (3, 5), (0, len(array)), (max(len(array) - 2, 0), len(array) + 5), (4, 4)):
            assert np.array_equal(times.part(start, stop), array[start:stop])
        for t in (-1.0, 0.0, array[len(array) // 2], array[len(array) // 2] + 1e-9, array[-1], array[-1] + 1.0):
            assert times.first_from(t) == np.searchsorted(array, t, "left")
            assert times.first_after(t) == np.searchsorted(array, t, "right")
