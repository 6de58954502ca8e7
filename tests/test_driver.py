"""The drivers and the sampling of tables at a run's steps: the same numbers as reading the tables
one step at a time."""

from __future__ import annotations

import numpy as np
import pytest

from dct_cosim.control.driver import Driver, FollowerGains, SpeedFollower
from dct_cosim.control.tables import StepSampler, Table1D


def test_a_sampled_table_gives_its_calls_bit_for_bit():
    rng = np.random.default_rng(5)
    knots = np.cumsum(rng.uniform(0.1, 2.0, 40))
    table = Table1D(knots, rng.normal(size=40))
    points = np.concatenate([knots, knots - 1e-12, [knots[0] - 3.0, knots[-1] + 3.0],
                             rng.uniform(knots[0] - 1.0, knots[-1] + 1.0, 2000)])
    assert table.sample(points).tolist() == [table(x) for x in points.tolist()]
    single = Table1D([2.0], [7.5])
    assert single.sample(np.array([0.0, 2.0, 9.0])).tolist() == [7.5, 7.5, 7.5]


def test_a_step_sampler_reads_a_function_at_the_steps_across_its_blocks_and_off_them():
    table = Table1D([0.0, 0.3, 1.0, 2.5], [1.0, -2.0, 4.0, 0.5])
    calls = []

    def function(times):
        calls.append(len(times))
        return table.sample(times), 2.0 * table.sample(times + 0.1)

    step = 1e-3
    sampler = StepSampler(function, step, block=64)
    for k in range(3000):
        t = k * step
        assert sampler(t) == (table(t), 2.0 * table(t + 0.1))
    assert calls == [64] * 47  # one evaluation a block
    assert sampler(0.0105) == (table(0.0105), 2.0 * table(0.1105))  # between two steps
    assert sampler(-5 * step) == (table(-5 * step), 2.0 * table(-5 * step + 0.1))  # back in time
    with pytest.raises(ValueError):
        StepSampler(function, 0.0)


def test_the_pedal_driver_clamps_its_tables():
    driver = Driver([(0.0, -0.5), (1.0, 1.5)], [(0.0, 100.0), (1.0, -100.0)], step=0.01)
    throttle, brake = zip(*(driver.update(k * 0.01) for k in range(101)), strict=True)
    assert min(throttle) == 0.0 and max(throttle) == 1.0 and throttle[50] == pytest.approx(0.5)
    assert min(brake) == 0.0 and brake[0] == 100.0 and brake[50] == 0.0


def test_the_speed_follower_reads_its_trace_as_one_lookup_a_step_would():
    # a drive: standing, a random walk about 30 km/h (accelerating and slowing), standing again
    rng = np.random.default_rng(8)
    time = np.arange(0.0, 60.0, 1.0)
    speed = np.clip(8.0 + np.cumsum(rng.normal(0.0, 1.0, len(time))), 0.0, None)
    speed[:4] = speed[-10:] = 0.0
    taken = {"stopped": 0, "throttle": 0, "brake": 0}
    gains = FollowerGains()
    follower = SpeedFollower(time, speed, 1e-3, gains)
    trace = Table1D(time, speed)
    integral, vehicle = 0.0, 0.0
    for k in range(0, 50_000, 7):
        t = k * 1e-3
        ahead = t + gains.preview_s
        target, acceleration, now = trace(ahead), trace(ahead + 0.5) - trace(ahead - 0.5), trace(t)
        assert [float(column[0]) for column in follower.references(np.array([t]))] == [target, acceleration, now]
        vehicle = 0.9 * vehicle + 0.1 * now
        throttle, brake = follower.update(t, vehicle)
        # the pedal law itself, from the trace read point by point
        if target < 0.05 and now < 0.05 and vehicle < 0.5:
            integral = 0.0
            assert (throttle, brake) == (0.0, gains.stop_brake_Nm)
            taken["stopped"] += 1
            continue
        error = now - vehicle
        demand = gains.acceleration * acceleration + gains.speed * target + gains.kp * error + gains.ki * integral
        if -1.0 < demand < 1.0 or (demand >= 1.0) != (error > 0.0):
            integral += error * 1e-3
        expected = (min(demand, 1.0), 0.0) if demand >= 0.0 else (0.0, min(-demand, 1.0) * gains.brake_Nm)
        assert (throttle, brake) == expected
        taken["throttle" if demand >= 0.0 else "brake"] += 1
    # every branch of the law is taken, each many times (of 7143 steps)
    assert min(taken.values()) > 300, taken
