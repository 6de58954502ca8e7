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


def test_a_pid_reads_zero_before_its_first_sample_and_filters_its_derivative_over_10_ms_by_default():
    assert PID(1.0, 0.0, 0.0, 0.01).output == 0.0
    pid = PID(kp=0.0, ki=0.0, kd=1.0, sample_time=0.001)
    assert pid.update(0.0) == 0.0
    # a slope of 2 through the filter's first step: alpha = dt / (0.01 + dt)
    assert pid.update(0.002) == pytest.approx(2.0 * 0.001 / 0.011, rel=1e-12)


def test_a_pid_integrates_only_while_it_is_not_pushing_into_a_limit():
    # dt 0.5, error 0.5: the integral moves in exact steps of 0.25 and stops on the limit itself
    pid = PID(kp=0.0, ki=1.0, kd=0.0, sample_time=0.5, out_min=-1.0, out_max=1.0)
    assert [pid.update(0.5) for _ in range(6)] == [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    assert pid.integral == 1.0
    assert pid.update(-0.5) == 0.75  # leaves the limit on the first sample that pulls back
    pid = PID(kp=0.0, ki=1.0, kd=0.0, sample_time=0.5, out_min=-1.0, out_max=1.0)
    assert [pid.update(-0.5) for _ in range(6)] == [-0.25, -0.5, -0.75, -1.0, -1.0, -1.0]
    assert pid.integral == -1.0
    assert pid.update(0.5) == -0.75


def test_a_pid_held_at_its_limit_by_the_proportional_or_derivative_term_does_not_wind_up():
    pid = PID(kp=1.0, ki=1.0, kd=0.0, sample_time=0.5, out_min=-1.0, out_max=1.0)
    assert [pid.update(2.0) for _ in range(5)] == [1.0] * 5
    assert pid.integral == 0.0
    assert pid.update(-0.5) == -0.75  # -0.5 from kp, -0.25 from the integral's first step
    # a derivative kick (unfiltered) that reaches the limit: no integration on that sample
    pid = PID(kp=0.0, ki=1.0, kd=1.0, sample_time=0.5, out_min=-1.0, out_max=1.0, derivative_filter_s=0.0)
    assert [pid.update(e) for e in (0.0, 0.5, 0.5)] == [0.0, 1.0, 0.25]


def test_a_pid_refuses_bad_settings_saying_which_and_accepts_equal_limits():
    with pytest.raises(ValueError, match=r"^sample_time must be positive$"):
        PID(1.0, 0.0, 0.0, sample_time=-0.01)
    with pytest.raises(ValueError, match=r"^out_min must not exceed out_max$"):
        PID(1.0, 0.0, 0.0, 0.01, out_min=1.0, out_max=0.0)
    fixed = PID(1.0, 0.0, 0.0, 0.01, out_min=2.0, out_max=2.0)
    assert fixed.update(5.0) == 2.0 and fixed.update(-5.0) == 2.0


@pytest.mark.parametrize("gains, filter_s", [({"kp": 2.0, "ki": 10.0, "kd": 0.01}, 0.01),
                                             ({"kp": 2.0, "ki": 10.0, "kd": 0.01, "derivative_filter_s": 0.05}, 0.05)])
def test_a_pid_from_a_gains_table_is_the_controller_of_those_gains(gains, filter_s):
    errors = [0.0, 0.1, 0.1, 0.2, 4.0, -10.0, 0.0]  # within the limits (the filter shows), through both, back
    made = PID.from_gains(gains, 0.01, -3.0, 5.0)
    expected = PID(2.0, 10.0, 0.01, 0.01, -3.0, 5.0, derivative_filter_s=filter_s)
    outputs = [made.update(e) for e in errors]
    assert outputs == [expected.update(e) for e in errors]
    assert max(outputs) == 5.0 and min(outputs) == -3.0


def test_a_reset_pid_starts_again_from_its_integral_without_a_derivative_kick():
    pid = PID(kp=1.0, ki=10.0, kd=1.0, sample_time=0.1, derivative_filter_s=0.0)
    for error in (1.0, 2.0, 3.0):
        pid.update(error)
    pid.reset()
    assert pid.update(0.5) == pytest.approx(0.5 + 10.0 * 0.05)  # kp e + ki e dt: no history
    pid.reset(integral=0.2)
    assert pid.update(0.0) == pytest.approx(2.0)
