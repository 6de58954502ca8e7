"""The manoeuvre battery (scenarios/battery): every scenario run closed loop through the FMU,
held to what a DCT engineer asks of a production TCU."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dct_cosim.analysis.driveability import driveability
from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.analysis.rating import EVENT_CLASSES, FEATURES
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.studies import random_drives as drives

BATTERY = sorted((SCENARIO_DIR / "battery").glob("*.toml"))

# What a production TCU is held to, owned here (not read from the code under test): every shift
# done within 1.2 s with a peak jerk below 15 m/s3 and less than 20 N.m of tie-up, the engine
# between 650 rpm and the rev limiter's full cut (6800 rpm and its 30 rpm hysteresis), and the
# energy account closed to 1e-4 of the throughput.
SHIFT_TIME_S = 1.2
SHIFT_JERK = 15.0
TIE_UP_NM = 20.0
MIN_ENGINE_RPM = 650.0
LIMIT_RPM = 6830.0
ENERGY = 1e-4
RPM = math.pi / 30

# what each scenario must show beyond the common criteria
EXPECT = {
    "over_rev_request_3_2": {"status": "refused", "shifts": []},
    "coast_down_to_stop": {"final_kmh": (-0.1, 0.5), "kinds": {"power_off_downshift"}},
    "coast_downshift_6_5": {"kinds": {"power_off_downshift"}},
    "coast_downshift_4_3": {"kinds": {"power_off_downshift"}},
    "upshift_power_off_3_4": {"kinds": {"power_off_upshift"}},
    "upshift_power_off_1_2": {"kinds": {"power_off_upshift"}},
    "downshift_power_on_3_2": {"kinds": {"power_on_downshift"}},
    "downshift_power_on_4_3": {"kinds": {"power_on_downshift"}},
    "upshift_2_3_part_load": {"kinds": {"power_on_upshift"}},
    "upshift_4_5_high_load": {"kinds": {"power_on_upshift"}},
    "kickdown_6_3": {"shifts": [(6, 3)]},                       # a direct skip across the shafts
    "skip_5_2_forced": {"shifts": [(5, 2)]},
    "skip_4_1_forced": {"shifts": [(4, 1)]},
    "skip_6_4_forced": {"shifts": [(6, 5), (5, 4)]},            # same shaft: through the gear between
    "change_of_mind_3_4_3": {"outcomes": ["redirected", "completed"], "final_gear": 3},
    "change_of_mind_kickdown": {"outcomes_start": ["redirected", "completed"]},
    "grade_hunting_10pct": {"max_shifts": 1},
    "tow_climb_12pct": {"max_shifts": 1},
    "hill_hold_creep_20pct": {"roll_back_m": 0.05},
    "hill_start_20pct": {"roll_back_m": 0.05, "final_kmh": (5.0, 100.0)},
    "tow_launch_12pct": {"final_kmh": (10.0, 100.0)},
    "wot_first_manual": {"shifts": [], "max_rpm": (6500.0, LIMIT_RPM)},
    "downhill_over_speed": {"shifts": [(2, 3)]},
    "reverse_launch": {"min_reverse_kmh": 5.0},
    "reverse_creep": {"min_reverse_kmh": 3.0},
    "stop_and_go": {"final_kmh": (10.0, 60.0)},
    "launch_wot": {"gears": {1, 2, 3, 4}},
}
# the driveability events besides the shifts that a driver feels in these, in order (driveability.py)
EVENTS = {
    "creep_brake_creep": ["creep", "stop", "creep"],
    "tip_in_tip_out_2nd": ["tip_in", "tip_out"],
    "brake_to_stop_hard": ["stop"],
    "coast_down_to_stop": ["stop"],
    "hill_start_20pct": ["launch"],
    "launch_wot": ["launch"],
    "launch_part_load": ["launch"],
    "stop_and_go": ["launch", "stop", "creep", "tip_in"],
    "coast_downshift_4_3": [],
    "hill_hold_on_clutch_20pct": ["launch"],  # held at the creep's edge: no stop after stop
}


@pytest.fixture(scope="module")
def plant(fmu):
    with make_plant(fmu()) as instance:
        yield instance


def test_the_random_drives_judge_no_more_leniently_than_the_battery():
    # `dct-cosim drives` says which random drives fail by its own limits: none looser than these
    assert drives.SHIFT_TIME_S <= SHIFT_TIME_S and drives.SHIFT_JERK <= SHIFT_JERK
    assert drives.TIE_UP_NM <= TIE_UP_NM and drives.ENERGY <= ENERGY
    assert drives.MIN_ENGINE_RPM >= MIN_ENGINE_RPM and drives.LIMIT_RPM <= LIMIT_RPM


def test_the_battery_is_broad():
    names = {path.stem for path in BATTERY}
    assert len(names) >= 25
    assert set(EXPECT) <= names


@pytest.mark.parametrize("path", BATTERY, ids=[path.stem for path in BATTERY])
def test_manoeuvre(path: Path, plant):
    result = run(load_scenario(path), plant=plant, progress=False)
    metrics = compute_metrics(result)
    expect = EXPECT.get(path.stem, {})
    assert result.status == expect.get("status", "ok"), result.error
    if result.status == "refused":  # the impossible request is named with its reason
        assert "would turn the engine" in result.error
    shifts = metrics["shifts"]
    for shift in shifts:
        name = f"{shift['from_gear']}-{shift['to_gear']} at {shift['start_s']:.2f} s"
        if shift["outcome"] == "completed":
            assert shift["duration_s"] <= SHIFT_TIME_S, name
        elif shift["outcome"] == "under way":  # cut off by the end of the run
            assert result.time[-1] - shift["start_s"] < SHIFT_TIME_S, name
        assert shift["peak_jerk_mps3"] <= SHIFT_JERK, name
        assert shift["tie_up_Nm"] <= TIE_UP_NM, name
    assert metrics["min_engine_speed_rpm"] >= MIN_ENGINE_RPM
    assert metrics["max_engine_speed_rpm"] <= LIMIT_RPM
    assert abs(metrics["energy_J"]["imbalance_ratio"]) <= ENERGY
    assert np.all(np.isfinite(result.outputs))
    done = [(s["from_gear"], s["to_gear"]) for s in shifts if s["outcome"] == "completed"]
    if "shifts" in expect:
        assert done == expect["shifts"]
    if "kinds" in expect:
        assert expect["kinds"] <= {s["kind"] for s in shifts}
    if "outcomes" in expect:
        assert [s["outcome"] for s in shifts] == expect["outcomes"]
    if "outcomes_start" in expect:
        assert [s["outcome"] for s in shifts][:2] == expect["outcomes_start"]
    if "final_gear" in expect:
        assert result.signal("gear_odd" if expect["final_gear"] % 2 else "gear_even")[-1] == expect["final_gear"]
        assert abs(result.signal("engine_speed")[-1] - result.signal(
            "solid_shaft_speed" if expect["final_gear"] % 2 else "hollow_shaft_speed")[-1]) < 1.0
    if "max_shifts" in expect:
        assert len(done) <= expect["max_shifts"], done  # no hunting
    if "roll_back_m" in expect:
        assert metrics["roll_back_m"] <= expect["roll_back_m"]
    if "final_kmh" in expect:
        low, high = expect["final_kmh"]
        assert low <= metrics["final_vehicle_speed_kmh"] <= high
    if "max_rpm" in expect:
        low, high = expect["max_rpm"]
        assert low <= metrics["max_engine_speed_rpm"] <= high
    if "min_reverse_kmh" in expect:
        assert -np.min(result.signal("vehicle_speed")) * 3.6 >= expect["min_reverse_kmh"]
    if "gears" in expect:
        assert expect["gears"] <= set(metrics["gears_reached"])
    # the driveability events: each shift the controller logged (and ended) once, at its start and
    # with its gears; the other events as the scenario makes them
    events = driveability(result.time, result, result.shifts)["events"]
    logged = [(s["start_s"], s["from_gear"], s["to_gear"]) for s in result.shifts if s["end_s"] is not None]
    assert [(e["start_s"], e["from_gear"], e["to_gear"]) for e in events if e["kind"] == "shift"] == logged
    assert all(0.0 <= e["start_s"] < e["end_s"] <= result.time[-1] for e in events)
    # what a rating file may name covers every class and feature the events have
    assert all(e["class"] in EVENT_CLASSES and set(e["features"]) <= set(FEATURES) for e in events)
    if path.stem in EVENTS:
        assert [e["kind"] for e in events if e["kind"] != "shift"] == EVENTS[path.stem]
