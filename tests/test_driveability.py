"""What a driver feels of the engine controller and the clutch protection, through the FMU: a
tip-in and a tip-out in gear, a rolling re-engagement, a minute held on the clutch on a steep
grade, a stop on the brakes (scenarios in scenarios/battery, which also holds them to the
battery's criteria)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from dct_cosim.analysis.metrics import jerk
from dct_cosim.contract import INPUTS, OUTPUTS
from dct_cosim.control.protection import ClutchProtection
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

BATTERY = SCENARIO_DIR / "battery"


@pytest.fixture(scope="module")
def plant(fmu):
    with make_plant(fmu()) as instance:
        yield instance


def test_a_tip_in_and_a_tip_out_in_second_are_smooth_and_the_shuffle_dies_out(plant):
    # 0 -> 60 % in 0.1 s at 30 km/h in 2nd, and back: the engine controller's shaping and anti-jerk
    # keep the jerk at 10 m/s3 and the shuffle falls to 10 % of its first swing in two periods
    # (about 0.3 s each in 2nd; with the pedal passed straight to the engine 63 % remain)
    result = run(load_scenario(BATTERY / "tip_in_tip_out_2nd.toml"), plant=plant, progress=False)
    assert result.status == "ok", result.error
    time, j = result.time, jerk(result)
    for start in (1.0, 3.0):
        assert np.max(np.abs(j[(time >= start) & (time < start + 0.9)])) <= 10.0, start
    # the shuffle: the oscillating part of the engine's speed ahead of the wheels in the gear
    twist = result.signal("engine_speed") - result.scenario.calibration.overall_ratio(2) * result.signal("wheel_speed")
    n = int(round(0.1 / result.sample_s))
    shuffle = twist - np.convolve(twist, np.ones(n) / n, mode="same")
    tip_in = (time >= 1.0) & (time < 1.4)
    k = np.flatnonzero(tip_in)[np.argmax(np.abs(shuffle[tip_in]))]
    preselection = time[1:][np.diff(result.signal("gear_odd")) != 0]  # a synchronizer's own jolt comes later
    end = min([c for c in preselection if c > time[k]] + [time[k] + 0.8])
    late = (time >= time[k] + 0.6) & (time < end)
    assert np.any(late)
    assert np.max(np.abs(shuffle[late])) <= 0.1 * abs(shuffle[k])
    tip_out = (time >= 3.0) & (time < 3.5)
    assert np.max(np.abs(shuffle[tip_out])) <= abs(shuffle[k])


def test_a_rolling_car_re_engages_within_half_a_second_without_a_jerk(plant):
    result = run(load_scenario(BATTERY / "rolling_reengage.toml"), plant=plant, progress=False)
    assert result.status == "ok", result.error
    time = result.time
    rolling = (time > 3.0) & (time < 8.0)
    assert np.all(result.signal("clutch1_capacity")[rolling] + result.signal("clutch2_capacity")[rolling] == 0.0)
    assert np.min(result.signal("vehicle_speed")[rolling]) * 3.6 > 5.0  # it rolls on, declutched ...
    assert result.signal("vehicle_speed")[np.argmax(time >= 8.0)] * 3.6 > 15.0  # ... and faster
    # the pedal from 8.0 s: which clutch drives, and when its slip has closed
    after = time >= 8.0
    odd, even = result.signal("clutch1_capacity"), result.signal("clutch2_capacity")
    clutch = "clutch2" if np.max(even[after]) > np.max(odd[after]) else "clutch1"
    gear = result.signal("gear_even" if clutch == "clutch2" else "gear_odd")[-1]
    assert gear == 2  # the gear the shift lines give 18-19 km/h at 30 % pedal
    slip = np.abs(result.signal(f"{clutch}_slip_speed"))
    locked = after & (slip < 2.0) & (result.signal(f"{clutch}_capacity") > 20.0)
    assert np.any(locked) and time[np.argmax(locked)] - 8.0 <= 0.5
    assert np.max(np.abs(jerk(result)[after])) <= 15.0


def _estimate_along(result) -> np.ndarray:
    """The TCU's facing estimate of clutch 1 as it was made: at each sample the outputs then and
    the commands that acted over the step before (the protection's estimator, replayed)."""
    scenario = result.scenario
    estimate = ClutchProtection(scenario.calibration.protection, scenario.step_s, scenario.calibration.engine_inertia)
    out, inp = result.outputs, result.inputs
    names = {name: OUTPUTS.index(name) for name in OUTPUTS}
    values = [estimate.facing["odd"]]
    for k in range(1, len(result.time)):
        m = SimpleNamespace(**{name: out[k, i] for name, i in names.items()})
        estimate.update(result.time[k], m, {"odd": inp[k - 1, INPUTS.index("clutch1_capacity")],
                                            "even": inp[k - 1, INPUTS.index("clutch2_capacity")]})
        values.append(estimate.facing["odd"])
    return np.array(values)


def test_a_minute_held_on_the_clutch_on_a_steep_grade_is_protected(plant):
    result = run(load_scenario(BATTERY / "hill_hold_on_clutch_20pct.toml"), plant=plant, progress=False)
    assert result.status == "ok", result.error
    events = [(e["event"], e["clutch"]) for e in result.clutch_protection]
    assert ("warning", "clutch1") in events and ("protection", "clutch1") in events and ("cooled", "clutch1") in events
    protection = result.scenario.calibration.protection
    facing = result.signal("clutch1_temperature")
    assert np.max(facing) < protection.protect  # no facing past the upper threshold
    # while protected the brakes hold the car, the clutch is open
    first = next(e["time_s"] for e in result.clutch_protection if e["event"] == "protection")
    held = (result.time > first + 0.5) & (result.time < first + 4.5)
    assert np.all(result.signal("clutch1_capacity")[held] == 0.0) and np.all(result.signal("brake_torque")[held] > 0)
    assert np.max(np.abs(result.signal("vehicle_speed")[held])) < 0.1
    # the TCU's estimate (it reads no plant temperature) stays within 15 K of the plant's facing
    assert np.max(np.abs(_estimate_along(result) - facing)) <= 15.0


def test_a_stop_on_the_brakes_settles_without_ringing(plant):
    result = run(load_scenario(BATTERY / "brake_to_stop_hard.toml"), plant=plant, progress=False)
    assert result.status == "ok", result.error
    time, speed = result.time, result.signal("vehicle_speed")
    stop = int(np.argmax((time > 1.0) & (np.abs(speed) < 0.01)))
    before = result.signal("vehicle_acceleration")[stop - 50]
    assert before < -2.5  # braking at about 3 m/s2 up to the stop
    after = (time > time[stop]) & (time < time[stop] + 0.5)
    acceleration = result.signal("vehicle_acceleration")[after]
    brake = result.signal("wheel_brake_torque")[after]
    # no rebound and no swing of the brake torque against the way it held the car
    assert np.max(acceleration) < 0.05 * abs(before)
    assert np.min(brake) > -0.1 * result.signal("brake_torque")[stop]
    assert math.isclose(float(speed[-1]), 0.0, abs_tol=1e-3)
