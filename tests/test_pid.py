"""PID controller: limits, anti-windup, derivative filter, sample time."""

from __future__ import annotations

import pytest

from dct_cosim.control.pid import PID
from dct_cosim.control.tables import Table1D


def test_proportional_and_integral_action():
    pid = PID(kp=2.0, ki=10.0, kd=0.0, sample_time=0.01)
    assert pid.update(1.0) == pytest.approx(2.0 + 10.0 * 0.01)
    assert pid.update(1.0) == pytest.approx(2.0 + 10.0 * 0.02)


def test_output_limits_and_no_windup():
    pid = PID(kp=1.0, ki=100.0, kd=0.0, sample_time=0.01, out_min=0.0, out_max=5.0)
    for _ in range(1000):
        assert pid.update(10.0) <= 5.0
    # the integral stopped growing at the limit, so the output leaves it as soon as the error reverses
    assert pid.update(-10.0) < 5.0
    assert pid.integral < 1.0


def test_filtered_derivative_settles_to_the_slope():
    pid = PID(kp=0.0, ki=0.0, kd=1.0, sample_time=0.001, derivative_filter_s=0.01)
    outputs = [pid.update(2.0 * 0.001 * k) for k in range(200)]  # a ramp of slope 2
    assert outputs[1] < 1.0  # filtered: no jump on the first sample
    assert outputs[-1] == pytest.approx(2.0, rel=1e-3)


def test_feed_forward_is_added_before_the_clamp():
    pid = PID(kp=1.0, ki=0.0, kd=0.0, sample_time=0.01, out_min=0.0, out_max=10.0)
    assert pid.update(1.0, feed_forward=20.0) == 10.0


def test_bad_construction_is_refused():
    with pytest.raises(ValueError):
        PID(1, 0, 0, sample_time=0.0)
    with pytest.raises(ValueError):
        PID(1, 0, 0, sample_time=0.01, out_min=1.0, out_max=0.0)


def test_table_interpolates_and_holds_its_ends():
    table = Table1D([0.0, 1.0, 2.0], [0.0, 10.0, 0.0])
    assert table(-1.0) == 0.0 and table(0.5) == 5.0 and table(1.5) == 5.0 and table(3.0) == 0.0
    with pytest.raises(ValueError):
        Table1D([0.0, 0.0], [1.0, 2.0])
