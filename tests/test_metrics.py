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
