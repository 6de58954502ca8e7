"""The FMI 3.0 FMU (`dct-cosim build --fmi 3`): the same kernel and integrator as the FMI 2.0
one behind the FMI 3.0 functions, Co-Simulation and Model Exchange."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from dct_cosim.analysis.results import replay_start_values
from dct_cosim.contract import INPUTS, OUTPUTS
from dct_cosim.cosim.master import run
from dct_cosim.cosim.result import RunResult
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.plants.build import build_fmu
from dct_cosim.plants.plant import FmuPlant
from dct_cosim.resources import SCENARIO_DIR


@pytest.fixture(scope="module")
def fmu3():
    return build_fmu(fmi_version=3)


@pytest.fixture(scope="module")
def kickdown() -> RunResult:
    result = run(load_scenario(SCENARIO_DIR / "battery" / "kickdown_6_3.toml"), progress=False)
    assert result.status == "ok", result.error
    return result


def test_the_fmi3_description_is_valid_and_declares_what_the_fmi2_one_does(fmu, fmu3):
    assert validate_fmu(str(fmu3)) == []
    two, three = read_model_description(str(fmu())), read_model_description(str(fmu3))
    assert three.fmiVersion == "3.0" and three.coSimulation is not None and three.modelExchange is not None
    variables = {v.name: v for v in three.modelVariables}
    assert variables["time"].causality == "independent"
    assert variables["gear_odd"].type == "Int32" and variables["throttle"].type == "Float64"
    assert variables["engine_speed"].unit == "rad/s"
    assert {v.name for v in two.modelVariables} == set(variables) - {"time"}
    assert [u.variable.name for u in two.outputs] == [u.variable.name for u in three.outputs]
    assert len(three.derivatives) == len(two.derivatives) > 0
    clutch = next(u for u in three.outputs if u.variable.name == "clutch1_torque")
    assert "clutch1_capacity" in {d.name for d in clutch.dependencies}


def test_fmi3_co_simulation_replays_the_run_as_fmi2_does(fmu3, kickdown):
    description = read_model_description(str(fmu3))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU3Slave(guid=description.guid, unzipDirectory=extract(str(fmu3)),
                      modelIdentifier=description.coSimulation.modelIdentifier)
    slave.instantiate()
    start = replay_start_values(kickdown)
    integers = [name for name in start if name.startswith("gear_")]
    reals = [name for name in start if name not in integers]
    slave.setFloat64([refs[n] for n in reals], [float(start[n]) for n in reals])
    slave.setInt32([refs[n] for n in integers], [int(start[n]) for n in integers])
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    output_refs = [refs[name] for name in OUTPUTS]
    real_inputs = [j for j, name in enumerate(INPUTS) if not name.startswith("gear_")]
    integer_inputs = [j for j, name in enumerate(INPUTS) if name.startswith("gear_")]
    rows = [slave.getFloat64(output_refs)]
    time, step = 0.0, kickdown.scenario.step_s
    for inputs in kickdown.inputs[:-1]:
        slave.setFloat64([refs[INPUTS[j]] for j in real_inputs], [float(inputs[j]) for j in real_inputs])
        slave.setInt32([refs[INPUTS[j]] for j in integer_inputs], [int(inputs[j]) for j in integer_inputs])
        slave.doStep(time, step)
        time += step
        rows.append(slave.getFloat64(output_refs))
    slave.terminate()
    slave.freeInstance()
    assert np.array_equal(np.array(rows), kickdown.outputs)  # the FMI 2.0 FMU's closed-loop run, bit for bit


def test_fmi3_model_exchange_integrates_as_the_fmi2_one(fmu, fmu3):
    signal = np.array([(0.0, 0.0, 0.0, 1), (0.2, 0.35, 0.0, 1), (0.2, 0.35, 80.0, 1), (2.0, 0.35, 80.0, 1)],
                      dtype=[("time", float), ("throttle", float), ("clutch1_capacity", float), ("gear_odd", np.int32)])
    names = ["engine_speed", "clutch1_torque", "vehicle_speed"]
    runs = [simulate_fmu(str(path), fmi_type="ModelExchange", input=signal, output=names, stop_time=2.0,
                         output_interval=1e-3, relative_tolerance=1e-6) for path in (fmu(), fmu3)]
    for name in names:
        assert np.max(np.abs(runs[0][name] - runs[1][name])) <= 1e-9 * np.ptp(runs[0][name]), name
    assert runs[1]["vehicle_speed"][-1] > 0.5


def test_fmi3_co_simulation_in_fmpys_simulate_fmu_agrees_with_fmi2(fmu, fmu3):
    with FmuPlant(fmu(), ["throttle"], ["engine_speed"]) as plant:
        plant.start()
        idle = float(plant.step([0.0], 1e-3)[0])
    result = simulate_fmu(str(fmu3), stop_time=1.0, step_size=1e-3, output_interval=1e-3, output=["engine_speed"])
    assert result["engine_speed"][1] == pytest.approx(idle, rel=1e-12)
