"""A closed-loop run replayed open loop: the same in every importer (Ecos in FMI 2.0 and 3.0), converged
in the communication step.

The run is a kickdown 6-3 from 100 km/h: a settled start in gear, a skip shift with the 5th
gear's sleeve leaving its dog teeth and the 3rd gear's synchronizing and engaging, and both
clutches slipping, sticking and handing over. Agreement is measured per output against its
range in the run, or against one unit of its resolution (`RESOLUTION`) for an output that
hardly moves (the slip of a locked synchronizer, the loss of an idle one).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ecos_step, ecospy_or_skip
from fmpy import read_model_description, simulate_fmu

from dct_cosim.analysis.results import replay_start_values
from dct_cosim.contract import INPUTS, OUTPUTS
from dct_cosim.cosim.master import run
from dct_cosim.cosim.result import RunResult
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.plants.build import build_fmu
from dct_cosim.plants.plant import FmuPlant
from dct_cosim.resources import SCENARIO_DIR

SCENARIO = "battery/kickdown_6_3"
RESOLUTION = {"rad/s": 1.0, "N.m": 1.0, "J": 10.0, "K": 0.1, "m/s": 0.01, "m/s2": 0.1, "kg/s": 1e-4, "kg": 1e-4,
              "1": 0.01}
# (10 J: a clutch that locks at synchronous speed, as 3rd's does here, loses a few mJ in its
# bristles that depend on where the communication points fall; launches lose 10-100 kJ)


@pytest.fixture(scope="module")
def closed_loop(fmu) -> RunResult:
    result = run(load_scenario(SCENARIO_DIR / f"{SCENARIO}.toml"), progress=False)
    assert result.status == "ok", result.error
    assert any(shift["skip"] for shift in result.shifts)  # the run really did the 6-3 skip
    return result


def _disagreement(result: RunResult, outputs: np.ndarray) -> tuple[float, str]:
    """Largest difference from the closed-loop run over the output's range (or resolution), and where."""
    floor = np.array([RESOLUTION.get(result.units[name], 1e-12) for name in OUTPUTS])
    scale = np.maximum(np.ptp(result.outputs, axis=0), floor)
    share = np.abs(outputs - result.outputs) / scale
    k, j = np.unravel_index(np.argmax(share), share.shape)
    return float(share[k, j]), f"{OUTPUTS[j]} at t={result.time[k]:.3f} s"


def _replay_fmpy(fmu_path, result: RunResult, substeps: int = 1) -> np.ndarray:
    """fmpy, the importer's own clock t += dt; each recorded step split into `substeps` equal ones."""
    dt = result.scenario.step_s / substeps
    with FmuPlant(fmu_path, INPUTS, OUTPUTS) as plant:
        plant.start(result.scenario.parameters, start_inputs=dict(zip(INPUTS, result.inputs[0], strict=True)),
                    start_states=result.start_values)
        rows = [plant.read()]
        for inputs in result.inputs[:-1]:
            for _ in range(substeps):
                outputs = plant.step(inputs, dt)
            rows.append(outputs)
    return np.array(rows)


def test_fmpy_replays_the_run_exactly(fmu, closed_loop):
    assert np.array_equal(_replay_fmpy(fmu(), closed_loop), closed_loop.outputs)


def test_simulate_fmu_replays_the_run_with_its_own_time_arithmetic(fmu, closed_loop):
    # simulate_fmu computes its communication points as t = k dt
    signals = np.zeros(len(closed_loop.time), dtype=[("time", float)] + [(name, float) for name in INPUTS])
    signals["time"] = closed_loop.time
    for j, name in enumerate(INPUTS):
        signals[name] = closed_loop.inputs[:, j]
    step = closed_loop.scenario.step_s
    replayed = simulate_fmu(str(fmu()), start_values=replay_start_values(closed_loop), input=signals, output=OUTPUTS,
                            step_size=step, output_interval=step, stop_time=float(closed_loop.time[-1]))
    outputs = np.column_stack([replayed[name] for name in OUTPUTS])
    assert np.array_equal(outputs[:len(closed_loop.time)], closed_loop.outputs)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_ecos_replays_the_run(fmu, closed_loop, fmi_version):
    ecospy = ecospy_or_skip()
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("plant", str(fmu() if fmi_version == 2 else build_fmu(fmi_version=3)))
    start = {f"plant::{name}": value for name, value in replay_start_values(closed_loop).items()}
    structure.add_parameter_set("start", start)
    simulation = ecospy.EcosSimulation(structure=structure, step_size=closed_loop.scenario.step_s)
    simulation.init(parameter_set="start")
    rows = [[simulation.get_real(f"plant::{name}") for name in OUTPUTS]]
    for inputs in closed_loop.inputs[:-1]:
        rows.append(ecos_step(simulation, INPUTS, inputs, OUTPUTS))
    simulation.terminate()
    assert np.array_equal(np.array(rows), closed_loop.outputs)


def test_libcosim_replays_the_run_on_its_nanosecond_clock(fmu, closed_loop):
    # libcosim keeps time in integer nanoseconds and hands each step over as a difference of two
    # doubles: the FMU must not let that round-off steer its integrator
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    path = fmu().resolve()
    refs = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    execution = CosimExecution.from_step_size(step_size=int(round(closed_loop.scenario.step_s * 1e9)))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(path), instance_name="plant"))
    for name, value in replay_start_values(closed_loop).items():
        if isinstance(value, int):
            execution.integer_initial_value(index, refs[name], value)
        else:
            execution.real_initial_value(index, refs[name], value)
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    reals = [j for j, name in enumerate(INPUTS) if not name.startswith("gear_")]
    integers = [j for j, name in enumerate(INPUTS) if name.startswith("gear_")]
    rows = []
    for inputs in closed_loop.inputs[:-1]:
        override.slave_real_values(index, [refs[INPUTS[j]] for j in reals], [float(inputs[j]) for j in reals])
        override.slave_integer_values(index, [refs[INPUTS[j]] for j in integers], [int(inputs[j]) for j in integers])
        execution.step()
        rows.append(observer.last_real_values(index, [refs[name] for name in OUTPUTS]))
    # (the FMU takes a step off the last by the round-off of the time it is taken at as that step)
    assert np.array_equal(np.vstack([closed_loop.outputs[:1], np.array(rows)]), closed_loop.outputs)


def test_a_tenth_of_the_communication_step_gives_the_same_run(fmu, closed_loop):
    # the dog teeth, the cones and the clutches' stick and slip are resolved by the integrator's
    # error control, not by where the communication points happen to fall
    worst, where = _disagreement(closed_loop, _replay_fmpy(fmu(), closed_loop, substeps=10))
    assert worst <= 1e-3, where


def _folder(tmp_path_factory) -> tuple:
    """A run made the way a user makes it (the CLI), and what its folder holds: the replay's start
    values, its inputs, and the outputs it recorded."""
    import json
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("folder") / "kickdown"
    subprocess.run([sys.executable, "-m", "dct_cosim.cli", "run", str(SCENARIO_DIR / f"{SCENARIO}.toml"),
                    "--out", str(out), "--no-plots", "--quiet"], check=True, capture_output=True)
    document = json.loads((out / "start_values.json").read_text())
    table = np.loadtxt(out / "inputs.csv", delimiter=",", skiprows=1)
    with open(out / "inputs.csv") as header:
        names = header.readline().strip().split(",")[1:]
    recorded = np.load(out / "timeseries.npz")
    outputs = np.column_stack([recorded[name] for name in OUTPUTS])
    return document, names, table, outputs


@pytest.fixture(scope="module")
def folder(tmp_path_factory, fmu):
    fmu()
    return _folder(tmp_path_factory)


def _disagreement_of(outputs: np.ndarray, recorded: np.ndarray) -> float:
    scale = np.maximum(np.ptp(recorded, axis=0), 1e-12)
    return float(np.max(np.abs(outputs - recorded) / scale))


def test_a_result_folder_replays_in_fmpy_from_its_files_alone(fmu, folder):
    # plain fmpy calls, nothing of dct-cosim's: the start values, then a row of inputs a step
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    document, names, table, recorded = folder
    description = read_model_description(str(fmu()))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    integers = set(document["integer_variables"])
    unzipped = extract(str(fmu()))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="replay")
    slave.instantiate()
    slave.setupExperiment(startTime=document["start_time_s"])
    for name, value in document["start_values"].items():
        if name in integers:
            slave.setInteger([refs[name]], [int(value)])
        else:
            slave.setReal([refs[name]], [float(value)])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    out_refs = [refs[name] for name in OUTPUTS]
    rows, t, step = [slave.getReal(out_refs)], document["start_time_s"], document["step_s"]
    for row in table[:-1, 1:]:
        values = dict(zip(names, row, strict=True))
        slave.setReal([refs[n] for n in names if n not in integers], [values[n] for n in names if n not in integers])
        slave.setInteger([refs[n] for n in names if n in integers], [int(values[n]) for n in names if n in integers])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        t += step
        rows.append(slave.getReal(out_refs))
    slave.terminate()
    slave.freeInstance()
    assert _disagreement_of(np.array(rows), recorded) <= 1e-9


def test_a_result_folder_replays_in_libcosim_from_its_files_alone(fmu, folder):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    document, names, table, recorded = folder
    path = fmu().resolve()
    refs = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    integers = set(document["integer_variables"])
    execution = CosimExecution.from_step_size(step_size=int(round(document["step_s"] * 1e9)))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(path), instance_name="plant"))
    for name, value in document["start_values"].items():
        if name in integers:
            execution.integer_initial_value(index, refs[name], int(value))
        else:
            execution.real_initial_value(index, refs[name], float(value))
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    rows = []
    for row in table[:-1, 1:]:
        override.slave_real_values(index, [refs[n] for n in names if n not in integers],
                                   [float(v) for n, v in zip(names, row, strict=True) if n not in integers])
        override.slave_integer_values(index, [refs[n] for n in names if n in integers],
                                      [int(v) for n, v in zip(names, row, strict=True) if n in integers])
        execution.step()
        rows.append(observer.last_real_values(index, [refs[name] for name in OUTPUTS]))
    assert _disagreement_of(np.vstack([recorded[:1], np.array(rows)]), recorded) <= 1e-9
