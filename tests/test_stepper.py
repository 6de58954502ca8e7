"""The C stepper under the plant: the same FMI calls as fmpy's own, bad inputs and outputs named, one library per
source."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from conftest import DRIVELINE_INPUTS, launch_and_shift_inputs
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from dct_cosim.plants import stepper
from dct_cosim.plants.plant import FmuPlant, PlantError

OUTPUTS = ["engine_speed", "clutch_input_speed", "hollow_shaft_speed", "vehicle_speed", "clutch1_torque",
           "clutch2_torque"]


def _fmpy_replay(path, inputs: np.ndarray, step: float) -> np.ndarray:
    """The inputs replayed through fmpy's FMU2Slave methods, every input set at every step."""
    description = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    reals = [i for i, name in enumerate(DRIVELINE_INPUTS) if not name.startswith("gear_")]
    integers = [i for i, name in enumerate(DRIVELINE_INPUTS) if name.startswith("gear_")]
    unzipped = extract(str(path))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="direct")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    rows, time = [], 0.0
    for row in inputs:
        slave.setReal([refs[DRIVELINE_INPUTS[i]] for i in reals], [float(row[i]) for i in reals])
        slave.setInteger([refs[DRIVELINE_INPUTS[i]] for i in integers], [int(row[i]) for i in integers])
        slave.doStep(currentCommunicationPoint=time, communicationStepSize=step)
        time += step
        rows.append(slave.getReal([refs[name] for name in OUTPUTS]))
    slave.terminate()
    slave.freeInstance()
    return np.array(rows)


def test_the_plant_steps_an_fmu_as_fmpy_does_bit_for_bit(fmu):
    # the stepper leaves out the set calls for inputs the instance holds: the results are those of
    # setting every input at every step
    _, inputs = launch_and_shift_inputs(stop=3.5)
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        ours = np.array([plant.step(row, 1e-3) for row in inputs])
        assert plant.time == pytest.approx(3.5, abs=1e-9)
    assert np.array_equal(ours, _fmpy_replay(fmu(), inputs, 1e-3))
    assert ours[-1, OUTPUTS.index("vehicle_speed")] > 1.0  # the inputs really drove the car


def test_a_replay_from_c_makes_the_steps_of_the_plant_stepped_row_by_row_bit_for_bit(fmu):
    _, inputs = launch_and_shift_inputs(stop=3.5)
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        stepped = np.array([plant.step(row, 1e-3) for row in inputs])
        plant.start()
        replayed = plant.replay(inputs, 1e-3)
        assert plant.time == pytest.approx(3.5, abs=1e-9)
        assert np.array_equal(replayed, stepped)
        # the plant goes on stepping from where the replay left it
        assert plant.step(inputs[-1], 1e-3)[OUTPUTS.index("vehicle_speed")] > 1.0
        with pytest.raises(PlantError, match=r"replay inputs of shape \(3, 2\), expected \(steps, 6\)"):
            plant.replay(np.zeros((3, 2)), 1e-3)
        bad = inputs[:5].copy()
        bad[3, DRIVELINE_INPUTS.index("gear_even")] = float("nan")
        plant.start()
        with pytest.raises(PlantError, match=r"Integer input 'gear_even' = nan at t=0.003000 s is no integer"):
            plant.replay(bad, 1e-3)


def test_a_gear_that_is_no_integer_and_the_wrong_number_of_inputs_are_named(fmu):
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        plant.step([0.3, 0.0, 0.0, 1, 0, 0.0], 1e-3)
        with pytest.raises(PlantError, match=r"Integer input 'gear_even' = nan at t=0.001000 s is no integer"):
            plant.step([0.3, 0.0, 0.0, 1, float("nan"), 0.0], 1e-3)
        with pytest.raises(PlantError, match=r"expected 6 numbers for the inputs throttle, clutch1_capacity"):
            plant.step([0.3, 0.0, 0.0], 1e-3)
        with pytest.raises(PlantError, match="expected 6 numbers"):
            plant.set_inputs(["full", 0.0, 0.0, 1, 0, 0.0])
        # a failed step leaves the plant usable: the good inputs go through, and time goes on
        assert plant.step([0.3, 0.0, 0.0, 1, 0, 0.0], 1e-3)[0] > 0.0
        assert plant.time == pytest.approx(2e-3)


# fmi2GetReal's signature, for an instance that misbehaves
GET_REAL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                            ctypes.POINTER(ctypes.c_double))


def test_an_output_that_is_not_finite_fails_the_step_and_names_the_output(fmu):
    # an FMU that hands out a NaN with fmi2OK: its own fmi2GetReal, then a NaN in one output
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        real_get = ctypes.CFUNCTYPE(ctypes.c_int)(plant._stepper.get_real)
        real_get.argtypes = GET_REAL._argtypes_

        def one_nan(component, refs, count, values):
            status = real_get(component, refs, count, values)
            values[1] = float("nan")
            return status

        misbehaving = GET_REAL(one_nan)
        plant.step([0.3, 0.0, 0.0, 1, 0, 0.0], 1e-3)
        plant._stepper.get_real = ctypes.cast(misbehaving, ctypes.c_void_p).value
        with pytest.raises(PlantError, match=r"non-finite plant outputs at t=0.002000 s \(clutch_input_speed = nan\)"):
            plant.step([0.3, 0.0, 0.0, 1, 0, 0.0], 1e-3)


def test_one_library_per_source_compiled_once(tmp_path, monkeypatch):
    first = stepper.library_path(tmp_path)
    compiled_at = first.stat().st_mtime_ns
    assert stepper.library_path(tmp_path) == first and first.stat().st_mtime_ns == compiled_at
    edited = tmp_path / "stepper.c"
    edited.write_text(stepper.SOURCE.read_text() + "\n/* edited */\n")
    monkeypatch.setattr(stepper, "SOURCE", edited)
    second = stepper.library_path(tmp_path)
    assert second != first and second.is_file()
    assert sorted(path.name for path in tmp_path.glob("*.so")) == sorted([first.name, second.name])  # no leftovers
