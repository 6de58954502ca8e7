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
from dct_cosim.control.protection import LOOKAHEAD_S, ClutchProtection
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


def _estimate_along(result, clutch: str = "clutch1") -> tuple[np.ndarray, np.ndarray]:
    """The TCU's facing estimate of `clutch` as it was made, and the compensation of its friction
    fade then: at each sample the outputs then and the torques asked over the step before (the
    protection's estimator, replayed)."""
    scenario = result.scenario
    cal = scenario.calibration
    estimate = ClutchProtection(cal.protection, scenario.step_s, cal.engine_inertia, fade=cal.friction_fade)
    shaft = "odd" if clutch == "clutch1" else "even"
    out, inp = result.outputs, result.inputs
    names = {name: OUTPUTS.index(name) for name in OUTPUTS}
    commands = {"odd": inp[:, INPUTS.index("clutch1_capacity")], "even": inp[:, INPUTS.index("clutch2_capacity")]}

    def asked(k: int) -> dict:  # the torques the TCU asked at sample k: its commands over the compensation then
        return {s: float(commands[s][k]) / estimate.compensation[s] for s in commands}

    values, compensation, before = [estimate.facing[shaft]], [estimate.compensation[shaft]], asked(0)
    for k in range(1, len(result.time)):
        m = SimpleNamespace(**{name: out[k, i] for name, i in names.items()})
        estimate.update(result.time[k], m, before)
        values.append(estimate.facing[shaft])
        compensation.append(estimate.compensation[shaft])
        before = asked(k)
    return np.array(values), np.array(compensation)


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
    estimate, _ = _estimate_along(result)
    assert np.max(np.abs(estimate - facing)) <= 15.0


def test_hot_clutches_pass_the_torque_the_tcu_asks_of_them(fmu):
    # a full-load launch and upshifts of the 1.6 T-GDI heat both facings past 350 degC, where they
    # grip a third less than the command assumes; the TCU scales its commands by its estimate's
    # fade, so each slipping clutch passes the torque the TCU wants (its command over the
    # compensation): 3 % on the median, 12 % at most (the friction's slip dependence, the estimate
    # 15 K off where the fade is steep), where the command alone passes a third less
    car = {"scenario.vehicle": str(SCENARIO_DIR / "vehicles" / "elantra_2022_7dct.toml"),
           "scenario.calibration": str(SCENARIO_DIR / "calibration" / "elantra_2022_7dct.toml"),
           "scenario.duration_s": 7.0}
    fmu("DCT.Driveline7")
    result = run(load_scenario(BATTERY / "launch_wot.toml", car), progress=False)
    assert result.status == "ok", result.error
    for clutch in ("clutch1", "clutch2"):
        facing = result.signal(f"{clutch}_temperature")
        assert np.max(facing) > 623.15
        _, compensation = _estimate_along(result, clutch)
        command = result.signal(f"{clutch}_capacity")[:-1]  # (each acts over the step to the next sample)
        passed = np.abs(result.signal(f"{clutch}_torque")[1:])
        hot = (facing[1:] > 573.15) & (np.abs(result.signal(f"{clutch}_slip_speed")[1:]) > 5.0) & (command > 50.0)
        assert np.count_nonzero(hot) > 100, clutch
        wanted = command[hot] / compensation[:-1][hot]
        ratio = passed[hot] / wanted
        assert abs(np.median(ratio) - 1.0) <= 0.03 and np.max(np.abs(ratio - 1.0)) <= 0.12, clutch
        assert np.median(passed[hot] / command[hot]) < 0.8, clutch


def test_the_protection_reads_a_fast_heating_facing_where_it_will_be_as_its_clutch_lets_go():
    # a full-load launch on a steep grade puts some 90 kW into a facing, which flashes up at
    # 1000 K/s and more: the protection acts on where the facing will be by the time its clutch has
    # let go, not on where it is, or the facing overshoots the limit while the clutch opens
    scenario = load_scenario(BATTERY / "hill_hold_on_clutch_20pct.toml")
    cal = scenario.calibration.protection
    estimate = ClutchProtection(cal, scenario.step_s, scenario.calibration.engine_inertia)
    estimate.facing["odd"] = cal.protect - 50.0
    assert 0.0 < estimate.level("odd") < 1.0
    estimate.heating["odd"] = 50.0 / LOOKAHEAD_S
    assert estimate.level("odd") == 1.0
    estimate.heating["odd"] = -1e4  # (a cooling facing is read where it is)
    assert estimate.level("odd") == pytest.approx((cal.protect - 50.0 - cal.warning) / (cal.protect - cal.warning))
    # the rate is the network's own: slip power in, conduction out
    m = SimpleNamespace(clutch1_slip_speed=400.0, clutch2_slip_speed=0.0, clutch_input_speed=450.0,
                        engine_speed=450.0, engine_torque=0.0, vehicle_speed=0.0)
    estimate.update(0.0, m, {"odd": 200.0, "even": 0.0})
    assert estimate.heating["odd"] > 1000.0


def test_the_friction_factor_adapts_on_a_steady_slip_only():
    # the torque a lone slipping clutch passes is the engine's less its inertia torque, which the
    # TCU knows only through a lagging filtered acceleration: with the engine's speed moving fast
    # (an inertia phase) that says nothing, held (a launch at its engine speed) it does
    scenario = load_scenario(BATTERY / "hill_hold_on_clutch_20pct.toml")
    cal = scenario.calibration

    def adapted(acceleration: float, engine_torque: float) -> float:
        estimate = ClutchProtection(cal.protection, scenario.step_s, cal.engine_inertia)
        for k in range(100):  # a second of the 10 ms task
            speed = 300.0 + acceleration * 0.01 * k
            m = SimpleNamespace(clutch1_slip_speed=speed - 100.0, clutch2_slip_speed=0.0, clutch_input_speed=speed,
                                engine_speed=speed, engine_torque=engine_torque, vehicle_speed=1.0)
            for _ in range(estimate.every):
                estimate.update(0.01 * k, m, {"odd": 100.0, "even": 0.0})
        return estimate.friction["odd"]

    assert adapted(0.0, 90.0) == pytest.approx(0.9, abs=1e-3)  # held: the clutch passes 90 of the 100 asked
    falling = -400.0  # rad/s2, the engine pulled down: its inertia torque is the clutch's share
    assert adapted(falling, 90.0 + cal.engine_inertia * falling) == 1.0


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
