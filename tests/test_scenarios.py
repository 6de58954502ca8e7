"""The paper's scenarios run through the FMU with the TCU, against the criteria of a real car."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description

from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.inputs.vehicle import load_vehicle
from dct_cosim.resources import SCENARIO_DIR

RPM = math.pi / 30


@pytest.fixture(scope="module")
def plant(fmu):
    with make_plant(fmu()) as instance:
        yield instance


def _run(plant, name: str):
    result = run(load_scenario(SCENARIO_DIR / f"{name}.toml"), plant=plant, progress=False)
    assert result.status == "ok", result.error
    return result, compute_metrics(result)


def test_vehicle_file_matches_the_fmu_start_values(fmu):
    variables = {v.name: v for v in read_model_description(str(fmu())).modelVariables}
    vehicle = load_vehicle(SCENARIO_DIR / "vehicles" / "focus.toml")
    for name, value in vehicle.parameters.items():
        assert float(variables[name].start) == pytest.approx(value, rel=1e-12), name


def test_upshift_1_2_has_a_torque_then_an_inertia_phase(plant):
    result, metrics = _run(plant, "upshift_1_2")
    (shift,) = metrics["shifts"]
    assert (shift["from_gear"], shift["to_gear"]) == (1, 2) and shift["completed"]
    assert shift["start_s"] == pytest.approx(8.2, abs=1e-9)
    assert shift["torque_phase_s"] > 0.05 and shift["inertia_phase_s"] > 0.1
    assert 0.8 <= shift["duration_s"] <= 1.3
    assert shift["torque_phase_min_output_torque_ratio"] > 0.2  # no tie-up
    assert shift["engine_flare_rpm"] < 100
    # after the shift the engine turns with the hollow shaft, 2nd gear ratio to the output shaft
    engine, hollow, output = (result.signal(name)[-1] for name in
                              ("engine_speed", "hollow_shaft_speed", "output_shaft_speed"))
    assert abs(engine - hollow) < 0.5
    assert hollow / output == pytest.approx(2.429 * 3.762, rel=2e-3)


def test_downshift_5_4_flares_then_locks_in_4th(plant):
    result, metrics = _run(plant, "downshift_5_4")
    (shift,) = metrics["shifts"]
    assert (shift["from_gear"], shift["to_gear"]) == (5, 4) and shift["completed"]
    assert shift["engine_flare_ratio"] <= 0.05  # the engine meets 4th's speed, a small flare at most
    assert shift["inertia_phase_s"] > 0 and shift["torque_phase_s"] > 0
    end = {name: result.signal(name)[-1] for name in ("engine_speed", "hollow_shaft_speed", "output_shaft_speed")}
    assert abs(end["engine_speed"] - end["hollow_shaft_speed"]) < 0.5
    assert end["hollow_shaft_speed"] / end["output_shaft_speed"] == pytest.approx(1.021 * 4.158, rel=2e-3)


def test_launch_locks_without_dragging_the_engine_down(plant):
    result, metrics = _run(plant, "launch")
    # (locked 3.2 s after the pedal: the engine's torque comes as its manifold fills, 0.3 s at idle)
    assert metrics["lock_time_s"] is not None and metrics["lock_time_s"] < 3.5
    assert metrics["min_engine_speed_rpm"] > 600
    assert abs(result.signal("clutch1_slip_speed")[-1]) < 0.5


def test_creep_holds_5_kmh_with_the_clutch_slipping(plant):
    result, metrics = _run(plant, "creep")
    creep = metrics["creep"]
    assert creep["max_abs_speed_error_kmh"] <= 0.5
    assert creep["min_clutch1_slip_rad_s"] > 1.0  # controlled slip, never locked
    assert metrics["min_engine_speed_rpm"] > 600


def test_uphill_tow_launch_reports_its_clutch_energy(plant):
    result, metrics = _run(plant, "uphill_tow_launch")
    assert metrics["lock_time_s"] is not None
    assert metrics["clutch1_energy_J"] > 5e3  # a heavy launch heats the clutch far more than a flat one
    assert result.signal("vehicle_speed")[-1] > 1.0


def test_whole_drive_reaches_every_gear_without_stalling(plant):
    result, metrics = _run(plant, "whole_drive")
    assert metrics["gears_reached"] == [1, 2, 3, 4, 5, 6]
    assert all(shift["completed"] for shift in metrics["shifts"])
    assert any(s["direction"] == "down" for s in metrics["shifts"])
    assert metrics["min_engine_speed_rpm"] > 600
    assert abs(metrics["energy_J"]["imbalance_ratio"]) < 0.01
    assert np.all(np.isfinite(result.outputs))
