"""The shift schedule without a plant: the desired gear from the lines and the protections, the
forced requests and their refusals, the load reserve, the kick-down, the preselection."""

from __future__ import annotations

import math

import pytest

from dct_cosim.contract import Measurements
from dct_cosim.control.schedule import BRISK_ACCELERATION, ShiftSchedule
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

KMH = 1 / 3.6


@pytest.fixture(scope="module")
def cal():
    return load_scenario(SCENARIO_DIR / "upshift_1_2.toml").calibration


def _m(cal, gear: int, kmh: float, **values: float) -> Measurements:
    """A car at `kmh` in `gear`, the engine turning with it."""
    wheel = kmh * KMH / cal.tire_radius
    fields = dict(vehicle_speed=kmh * KMH, output_shaft_speed=wheel, wheel_speed=wheel,
                  engine_speed=wheel * abs(cal.overall_ratio(gear)), engine_torque=60.0, engine_torque_demand=60.0)
    fields.update(values)
    return Measurements(**fields)


def test_the_engine_speed_in_another_gear_and_the_downshift_limit(cal):
    schedule = ShiftSchedule(cal, True)
    m = _m(cal, 4, 60.0)
    for gear in (1, 2, 3, 4, 5, 6, -1):
        assert schedule.engine_speed_in(m, gear) == pytest.approx(m.output_shaft_speed * abs(cal.overall_ratio(gear)))
    fast = _m(cal, 4, 120.0)
    limit = cal.schedule.max_downshift_speed
    for gear in (1, 2, 3):
        assert schedule.over_revs(fast, gear) == (schedule.engine_speed_in(fast, gear) > limit)
    assert schedule.over_revs(fast, 1) and not schedule.over_revs(fast, 5)


def test_an_upshift_must_leave_the_reserve_acceleration_unless_the_car_accelerates_briskly(cal):
    schedule = ShiftSchedule(cal, True)
    reserve = cal.schedule.reserve_acceleration

    def left_after(m, gear, new):  # the acceleration the new gear would leave, by hand
        mass = lambda g: cal.drive_off.vehicle_mass + cal.engine_inertia * (cal.overall_ratio(g) / cal.tire_radius) ** 2  # noqa: E731
        drive = lambda g: m.engine_torque_demand * abs(cal.overall_ratio(g)) / cal.tire_radius  # noqa: E731
        resistance = drive(gear) - mass(gear) * m.vehicle_acceleration
        return (drive(new) - resistance) / mass(new)

    easy = _m(cal, 2, 40.0, vehicle_acceleration=0.7, engine_torque_demand=10.0)
    assert left_after(easy, 2, 3) >= reserve and schedule.reserve_allows(easy, 2, 3)
    steep = _m(cal, 2, 40.0, vehicle_acceleration=0.0, engine_torque_demand=80.0)  # all of it held by a grade
    assert left_after(steep, 2, 3) < reserve and not schedule.reserve_allows(steep, 2, 3)
    brisk = _m(cal, 2, 40.0, vehicle_acceleration=BRISK_ACCELERATION + 0.01, engine_torque_demand=400.0)
    assert left_after(brisk, 2, 3) < reserve and schedule.reserve_allows(brisk, 2, 3)


def test_the_torque_the_pedal_asks_is_the_pedal_maps_share_of_full_load_or_the_engines_own(cal):
    schedule = ShiftSchedule(cal, True)
    m = _m(cal, 3, 50.0, engine_torque=20.0)
    fraction = 0.4 if cal.pedal_map is None else cal.pedal_map(0.4)
    assert schedule.asked_torque(m, 0.4) == pytest.approx(fraction * cal.engine_full_load(m.engine_speed))
    assert schedule.asked_torque(dataclass_replace(m, engine_torque=400.0), 0.0) == 400.0


def dataclass_replace(m: Measurements, **values: float) -> Measurements:
    import dataclasses

    return dataclasses.replace(m, **values)


def test_protections_come_first_then_the_forced_requests_then_the_lines(cal):
    s = cal.schedule
    schedule = ShiftSchedule(cal, True)
    assert schedule.desired(5.0, _m(cal, -1, 10.0), 0.3, -1, 0.0).gear == -1  # reverse: never shifted
    revving = _m(cal, 2, 50.0, engine_speed=s.over_speed + 10.0, engine_torque_demand=-5.0)
    over = schedule.desired(5.0, revving, 0.0, 2, 4.9)
    assert (over.gear, over.reason) == (3, "over-speed")  # the wheels drive the engine: even within the gear time
    manual = ShiftSchedule(cal, False)
    assert manual.desired(5.0, _m(cal, 2, 90.0), 0.3, 2, 0.0).gear == 2  # no lines in manual
    limit = _m(cal, 2, 50.0, engine_speed=s.upshift_speed + 5.0, engine_torque_demand=150.0)
    assert (schedule.desired(5.0, limit, 0.9, 2, 4.9).reason) == "rev limit"
    lugging = _m(cal, 4, 30.0, engine_speed=s.min_drive_speed - 5.0)
    low = schedule.desired(5.0, lugging, 0.2, 4, 4.9)
    assert (low.gear, low.reason) == (3, "low engine speed")
    # within the minimum gear time the lines wait, unless kick-down or braking
    slow = _m(cal, 4, 10.0, engine_speed=s.min_drive_speed + 50.0)  # below 4th's line, the engine not lugging
    assert schedule.desired(5.0, slow, 0.1, 4, 5.0 - 0.5 * s.min_gear_time_s).gear == 4
    braked = schedule.desired(5.0, slow, 0.0, 4, 5.0 - 0.5 * s.min_gear_time_s, braking=True)
    assert braked.gear < 4 and braked.reason == "schedule"


def test_the_lines_shift_down_below_and_up_above_their_speeds(cal):
    s = cal.schedule
    schedule = ShiftSchedule(cal, True)
    throttle = 0.3
    speed = s.upshift_kmh[2](throttle) + 5.0  # above the 2-3 line, below the 3-4 one?
    up = schedule.desired(10.0, _m(cal, 2, speed, vehicle_acceleration=1.0), throttle, 2, 0.0)
    assert up.gear > 2 and up.reason == "schedule"
    assert all(speed > s.upshift_kmh[g](throttle) for g in range(2, up.gear))
    assert up.gear == cal.top_gear or speed <= s.upshift_kmh[up.gear](throttle)
    braking = schedule.desired(10.0, _m(cal, 2, speed), throttle, 2, 0.0, braking=True)
    assert braking.gear == 2  # braking: no upshift from the lines
    down_speed = s.downshift_kmh[4](throttle) - 1.0
    down = schedule.desired(10.0, _m(cal, 4, down_speed), throttle, 4, 0.0)
    assert down.gear < 4 and down.reason == "schedule"
    assert all(down_speed < s.downshift_kmh[g](throttle) for g in range(down.gear + 1, 5))
    steady = _m(cal, 4, 0.5 * (s.downshift_kmh[4](throttle) + s.upshift_kmh[4](throttle)))
    kept = schedule.desired(10.0, steady, throttle, 4, 0.0)
    assert (kept.gear, kept.reason) == (4, "")  # between its lines the gear stays, no reason


def test_a_kick_down_skips_gears_within_its_speed_and_time_limits(cal):
    s = cal.schedule
    schedule = ShiftSchedule(cal, True)
    m = _m(cal, 6, 70.0, engine_torque_demand=100.0)
    kick = schedule.desired(10.0, m, 1.0, 6, 9.99)  # within the gear time: a kick-down does not wait
    assert kick.reason == "kick-down" and kick.gear < 6
    assert schedule.engine_speed_in(m, kick.gear) <= s.kickdown_max_speed
    assert schedule.kickdown_time(m, 1.0, 6, kick.gear) <= s.kickdown_max_s
    lower = kick.gear - 1
    assert lower < 1 or schedule.engine_speed_in(m, lower) > s.kickdown_max_speed or \
        schedule.kickdown_time(m, 1.0, 6, lower) > s.kickdown_max_s or 70.0 >= s.downshift_kmh[kick.gear](1.0)
    assert schedule.kickdown_time(m, 1.0, 6, 4) >= schedule.kickdown_time(m, 1.0, 6, 5) > 0.0  # a longer flare


def test_forced_requests_are_taken_in_time_and_an_over_revving_one_is_refused_and_said(cal):
    schedule = ShiftSchedule(cal, True, forced_shifts=[(2.0, 1), (1.0, 3), (3.0, 3)])
    fast = _m(cal, 3, 100.0)
    assert schedule.desired(0.5, fast, 0.2, 3, 0.0).reason != "forced"  # not yet
    # at 2 s the 3-1 comes (the 1.0 s request for 3rd, the gear it is in, is passed over)
    assert schedule.desired(2.0, fast, 0.2, 3, 0.0).reason != "forced"
    assert len(schedule.refusals) == 1
    refusal = schedule.refusals[0]
    rpm = schedule.engine_speed_in(fast, 1) * 30 / math.pi
    assert refusal["from_gear"] == 3 and refusal["to_gear"] == 1 and refusal["time_s"] == 2.0
    assert refusal["reason"] == (f"the 3-1 downshift requested at t=2.000 s would turn the engine at {rpm:.0f} rpm "
                                 f"(highest allowed {cal.schedule.max_downshift_speed * 30 / math.pi:.0f} rpm)")
    taken = schedule.desired(3.0, _m(cal, 2, 40.0), 0.2, 2, 0.0)
    assert (taken.gear, taken.reason) == (3, "forced")
    schedule.forced_done(4)  # not the request under way: kept
    assert schedule.forced == [(3.0, 3)]
    schedule.forced_done(3)
    assert schedule.forced == []


def test_the_gear_for_a_speed_is_the_lines_gear_from_first_up(cal):
    s = cal.schedule
    schedule = ShiftSchedule(cal, True)
    assert schedule.gear_for(_m(cal, 1, 3.0), 0.2) == 1
    speed = s.upshift_kmh[3](0.2) + 1.0
    gear = schedule.gear_for(_m(cal, 1, speed), 0.2)
    assert gear >= 4 and all(speed > s.upshift_kmh[g](0.2) for g in range(1, gear))
    assert schedule.gear_for(_m(cal, 1, 250.0), 0.2) == cal.top_gear


def test_the_preselection_follows_the_acceleration_and_the_pedal_within_the_idle_shafts_speed(cal):
    s = cal.schedule
    schedule = ShiftSchedule(cal, True)
    cruising = _m(cal, 3, 60.0, vehicle_acceleration=0.0)
    assert schedule.preselect(cruising, 0.0, -1, 2) == 0 and schedule.preselect(cruising, 0.0, 0, 2) == 0
    assert schedule.preselect(_m(cal, 1, 10.0), 0.0, 1, 0) == 2  # from 1st only up
    assert schedule.preselect(_m(cal, 6, 120.0), 0.0, cal.top_gear, 0) == cal.top_gear - 1
    gaining = _m(cal, 3, 60.0, vehicle_acceleration=s.preselect_acceleration + 0.1)
    losing = _m(cal, 3, 60.0, vehicle_acceleration=-s.preselect_acceleration - 0.1)
    assert schedule.preselect(gaining, 0.0, 3, 2) == 4 and schedule.preselect(losing, 0.0, 3, 4) == 2
    assert schedule.preselect(gaining, 50.0, 3, 4) == 2  # braking: down
    assert schedule.preselect(cruising, 0.0, 3, 2) == 2 and schedule.preselect(cruising, 0.0, 3, 4) == 4  # kept
    assert schedule.preselect(cruising, 0.0, 3, 5) == 4  # (not a neighbour: the upper one)
    fast = _m(cal, 2, 0.0, output_shaft_speed=s.preselect_max_speed / abs(cal.overall_ratio(1)) + 1.0)
    assert schedule.preselect(fast, 0.0, 2, 0) == 3  # 1st would spin its shaft too fast
    flying = _m(cal, 2, 0.0, output_shaft_speed=1e4)
    assert schedule.preselect(flying, 0.0, 2, 1) == 0
