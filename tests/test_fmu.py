"""The Driveline FMU as other FMI tools see it: validation, fmpy defaults, Ecos, state, instances, errors."""

from __future__ import annotations

import ctypes
import shutil
import zipfile

import numpy as np
import pytest
from conftest import DRIVELINE_INPUTS, ecos_step, ecospy_or_skip, launch_and_shift_inputs, missing
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary
from fmpy.validation import validate_fmu

from dct_cosim.contract import INPUTS
from dct_cosim.plants.plant import FmuPlant, PlantError

OUTPUTS = ["engine_speed", "clutch_input_speed", "solid_shaft_speed", "hollow_shaft_speed", "output_shaft_speed",
           "vehicle_speed", "clutch1_torque", "clutch2_torque", "output_shaft_torque", "input_shaft_torque"]


def test_model_description_is_valid(fmu):
    assert validate_fmu(str(fmu())) == []


def test_model_description_has_units_causality_and_outputs(fmu):
    description = read_model_description(str(fmu()))
    variables = {v.name: v for v in description.modelVariables}
    assert {v.name for v in description.modelVariables if v.causality == "input"} == set(INPUTS)
    # gear selections are discrete: an interpolating importer never passes through neutral
    assert variables["gear_odd"].type == "Integer" and variables["gear_odd"].variability == "discrete"
    assert float(variables["throttle"].min) == 0.0 and float(variables["throttle"].max) == 1.0
    assert variables["engine_speed"].unit == "rad/s"
    assert variables["output_shaft_torque"].unit == "N.m"
    assert variables["vehicle.m"].causality == "parameter" and variables["vehicle.m"].variability == "tunable"
    assert float(variables["i1"].start) == pytest.approx(3.917)
    assert variables["gear1.ratio"].causality == "calculatedParameter"
    outputs = [unknown.variable.name for unknown in description.outputs]
    for name in [*OUTPUTS, "engine_work", "stored_energy", "clutch1_slip_speed", "vehicle_acceleration"]:
        assert name in outputs


def test_simulate_fmu_runs_with_its_defaults(fmu):
    result = simulate_fmu(str(fmu()))
    assert result["time"][-1] == pytest.approx(10.0)
    # engine idles with the clutches open: the idle governor holds it near 800 rpm
    assert np.all(np.abs(result["engine_speed"][result["time"] > 1.0] - 83.78) < 3.0)


def _run_fmpy(path, time, inputs):
    with FmuPlant(path, DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        return np.array([plant.step(row, time[1] - time[0]) for row in inputs])


def test_ecos_gives_the_same_outputs_as_fmpy(fmu):
    ecospy = ecospy_or_skip()
    time, inputs = launch_and_shift_inputs(stop=2.0)
    reference = _run_fmpy(fmu(), time, inputs)

    structure = ecospy.EcosSimulationStructure()
    structure.add_model("plant", str(fmu()))
    simulation = ecospy.EcosSimulation(structure=structure, step_size=time[1] - time[0])
    simulation.init()
    ecos = np.empty_like(reference)
    for k, row in enumerate(inputs):
        ecos[k] = ecos_step(simulation, DRIVELINE_INPUTS, row, OUTPUTS)
    simulation.terminate()
    scale = np.maximum(np.max(np.abs(reference), axis=0), 1e-12)
    assert np.max(np.abs(ecos - reference) / scale) <= 1e-9
    assert reference[-1, OUTPUTS.index("vehicle_speed")] > 1.0  # the sequence really drove the car


def test_get_and_set_state_reproduce_a_step_exactly(fmu):
    time, inputs = launch_and_shift_inputs(stop=1.2)
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        for row in inputs[:1000]:
            plant.step(row, 1e-3)
        saved = plant.save_state()  # serialized
        in_memory = plant._fmu.getFMUstate()  # and kept by the FMU, as an importer may
        first = [plant.step(row, 1e-3) for row in inputs[1000:1100]]
        plant.restore_state(saved)
        again = [plant.step(row, 1e-3) for row in inputs[1000:1100]]
        plant.restore_state(saved)  # the same state twice: it was copied, not consumed
        third = [plant.step(row, 1e-3) for row in inputs[1000:1100]]
        plant._fmu.setFMUstate(in_memory)  # behind the plant's back: its time and input record go back by hand
        plant._fmu.freeFMUstate(in_memory)
        plant.time = saved[0]
        plant._forget_inputs()
        from_memory = [plant.step(row, 1e-3) for row in inputs[1000:1100]]
    assert not np.array_equal(inputs[999], inputs[1099])  # the restored state's inputs are not the last ones
    assert np.array_equal(np.array(first), np.array(again))
    assert np.array_equal(np.array(first), np.array(third))
    assert np.array_equal(np.array(first), np.array(from_memory))


def test_two_instances_stepped_alternately_match_each_alone(fmu):
    time, inputs = launch_and_shift_inputs(stop=1.5)
    other_inputs = inputs.copy()
    other_inputs[:, 0] = 0.6  # a different throttle for the second instance
    alone_a = _run_fmpy(fmu(), time, inputs)
    alone_b = _run_fmpy(fmu(), time, other_inputs)
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS, instance_name="a") as a, \
            FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS, instance_name="b") as b:
        a.start()
        b.start()
        both_a, both_b = [], []
        for row_a, row_b in zip(inputs, other_inputs, strict=True):
            both_a.append(a.step(row_a, 1e-3))
            both_b.append(b.step(row_b, 1e-3))
    assert np.array_equal(np.array(both_a), alone_a)
    assert np.array_equal(np.array(both_b), alone_b)
    assert not np.array_equal(alone_a, alone_b)


def test_reset_reproduces_a_fresh_run(fmu):
    time, inputs = launch_and_shift_inputs(stop=0.8)
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        first = np.array([plant.step(row, 1e-3) for row in inputs])
        plant.start()  # fmi2Reset and a new initialisation
        second = np.array([plant.step(row, 1e-3) for row in inputs])
    assert np.array_equal(first, second)


def test_negative_inertia_is_an_fmi_error_with_a_message(fmu):
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        with pytest.raises(PlantError, match=r"parameter 'Ie' = -0.2 is outside \[1e-09, inf\]"):
            plant.start({"Ie": -0.2})


def test_nan_input_is_an_fmi_error_with_a_message(fmu):
    with FmuPlant(fmu(), DRIVELINE_INPUTS, OUTPUTS) as plant:
        plant.start()
        plant.step([0.3, 0, 0, 1, 0, 0], 1e-3)
        with pytest.raises(PlantError, match="value for 'throttle' is not finite"):
            plant.step([float("nan"), 0, 0, 1, 0, 0], 1e-3)


def test_integer_gear_inputs_are_read_and_written_as_integers_only(fmu):
    from fmpy.fmi1 import FMICallException

    with FmuPlant(fmu(), DRIVELINE_INPUTS, ["engine_speed"]) as plant:
        plant.start(start_inputs={"gear_odd": 3, "gear_even": 4})
        gear_odd = plant.variables["gear_odd"].valueReference
        assert plant._fmu.getInteger([gear_odd]) == [3]
        with pytest.raises(FMICallException):
            plant._fmu.setReal([gear_odd], [1.0])
        assert "'gear_odd' (value reference" in plant.messages[-1] and "is of type Integer" in plant.messages[-1]


def test_model_description_declares_base_units_log_categories_and_tolerance(fmu):
    description = read_model_description(str(fmu()))
    assert all(unit.baseUnit is not None for unit in description.unitDefinitions)
    torque = next(u for u in description.unitDefinitions if u.name == "N.m").baseUnit
    assert (torque.kg, torque.m, torque.s) == (1, 2, -2)
    assert {c.name for c in description.logCategories} == {"logStatusError", "logStatusWarning", "logAll"}
    assert float(description.defaultExperiment.tolerance) == 5e-5


def test_the_shipped_sources_rebuild_with_fmpy_to_the_same_results(fmu, tmp_path):
    if shutil.which("cmake") is None:
        missing("cmake is not installed (fmpy's build of the shipped sources runs it)", "apt-get install cmake")
    unpacked = tmp_path / "fmu"
    with zipfile.ZipFile(fmu()) as archive:
        archive.extractall(unpacked)
    shutil.rmtree(unpacked / "binaries")
    build_platform_binary(unpacked.resolve())  # fmpy's own CMake build: the listed sources, no extra defines
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as archive:
        for path in unpacked.rglob("*"):
            archive.write(path, path.relative_to(unpacked))
    time, inputs = launch_and_shift_inputs(stop=3.0)
    assert np.array_equal(_run_fmpy(fmu(), time, inputs), _run_fmpy(rebuilt, time, inputs))


def _piecewise_constant(pieces: list[tuple], stop: float) -> np.ndarray:
    """fmpy input signal holding each row until the next: a repeated time stamp is a step."""
    rows = []
    for k, piece in enumerate(pieces):
        if k:
            rows.append((piece[0], *pieces[k - 1][1:]))
        rows.append(piece)
    rows.append((stop, *pieces[-1][1:]))
    names = ["throttle", "clutch1_capacity", "clutch2_capacity", "gear_odd", "gear_even"]
    types = [("time", float)] + [(n, float) for n in names[:3]] + [(n, np.int32) for n in names[3:]]
    return np.array(rows, dtype=types)


def test_model_exchange_agrees_with_co_simulation(fmu):
    # a launch in 1st with capacity steps (stick and slip), the 2nd gear synchronized and a clutch
    # swap, integrated by fmpy's CVode (Model Exchange) and by the FMU itself (Co-Simulation)
    pieces = [(0.0, 0.0, 0.0, 0.0, 1, 0), (0.2, 0.35, 0.0, 0.0, 1, 0), (0.3, 0.35, 40.0, 0.0, 1, 0),
              (0.6, 0.35, 80.0, 0.0, 1, 0), (1.0, 0.35, 120.0, 0.0, 1, 2), (2.0, 0.35, 60.0, 75.0, 1, 2),
              (2.2, 0.35, 0.0, 150.0, 1, 2)]
    stop = 3.0
    signal = _piecewise_constant(pieces, stop)
    runs = {kind: simulate_fmu(str(fmu()), fmi_type=kind, input=signal, output=OUTPUTS, stop_time=stop,
                               step_size=1e-3, output_interval=1e-3, relative_tolerance=1e-7)
            for kind in ("ModelExchange", "CoSimulation")}
    # compare between the steps of the inputs (at a step the outputs of the two differ by which
    # side of it they report)
    grid = np.arange(0.0, stop, 1e-3)
    grid = grid[np.min(np.abs(grid[:, None] - np.array([p[0] for p in pieces])[None, :]), axis=1) > 1e-9]
    exchange, cosimulation = ({name: np.interp(grid, run["time"], run[name]) for name in OUTPUTS}
                              for run in runs.values())
    for name in OUTPUTS:
        assert np.max(np.abs(exchange[name] - cosimulation[name])) <= 1e-4 * np.ptp(cosimulation[name]), name
    assert cosimulation["vehicle_speed"][-1] > 1.0 and np.ptp(cosimulation["clutch2_torque"]) > 50.0


def _exchange_model(path: str, description):
    """A Model Exchange instance of the FMU, initialised, in continuous-time mode."""
    from fmpy.fmi2 import FMU2Model

    model = FMU2Model(guid=description.guid, unzipDirectory=extract(path),
                      modelIdentifier=description.modelExchange.modelIdentifier)
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.enterContinuousTimeMode()
    return model


def test_calls_of_the_other_interface_type_are_errors(fmu):
    path = str(fmu())
    description = read_model_description(path)
    model = _exchange_model(path, description)
    states = np.zeros(len(description.derivatives))
    model.getContinuousStates(states.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), len(states))
    derivatives = np.zeros_like(states)
    model.getDerivatives(derivatives.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), len(derivatives))
    engine = [i for i, d in enumerate(description.derivatives) if d.variable.name == "der(engine.w)"][0]
    assert states[engine] == pytest.approx(83.78) and np.all(np.isfinite(derivatives))
    do_step = model.dll.fmi2DoStep
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert do_step(model.component, 0.0, 1e-3, 1) == 3  # fmi2Error: the importer integrates
    model.terminate()
    model.freeInstance()


def test_output_dependencies_name_every_input_that_acts_at_once(fmu):
    description = read_model_description(str(fmu()))
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in description.outputs}
    assert "clutch1_capacity" in declared["clutch1_torque"] and "throttle" not in declared["clutch1_torque"]
    assert declared["vehicle_speed"] == {"vehicle.w"}  # a state, no input acts on it at once
    # completeness, measured: in a launch (clutch slipping, 1st engaged, 2nd preselected, brake
    # dragging), change each input alone and read the outputs without a step
    with FmuPlant(fmu(), INPUTS, list(declared)) as plant:
        plant.start(start_inputs={"gear_odd": 1, "gear_even": 2})
        base = [0.4, 60.0, 0.0, 1, 2, 0.05, 200.0, 150.0, -1000.0]
        for _ in range(300):
            before = plant.step(base, 1e-3)
        moved_by = {}
        for j, name in enumerate(INPUTS):
            changed = list(base)
            changed[j] = {"gear_odd": 3, "gear_even": 4, "throttle": 0.5, "grade": 0.1}.get(name, base[j] * 0.9 + 1.0)
            plant.set_inputs(changed)
            after = plant.read()
            moved = {output for output, a, b in zip(declared, before, after, strict=True)
                     if abs(a - b) > 1e-12 * (1.0 + abs(a))}
            assert all(name in declared[output] for output in moved), (name, moved)
            moved_by[name] = moved
            plant.set_inputs(base)
    # the probe did reach the direct paths; the throttle reaches the torque only through the
    # manifold's filling (a state), never at once
    assert "clutch1_torque" in moved_by["clutch1_capacity"] and "throttle" not in declared["engine_torque"]
    assert "wheel_brake_torque" in moved_by["brake_torque"] and "vehicle_acceleration" in moved_by["grade"]


def test_the_structural_jacobian_pattern_holds_every_sensitivity(fmu):
    # the solver perturbs the states whose derivatives share no row together (column
    # compression): a sensitivity outside the pattern would be lost. Probed by Model Exchange at
    # states of a launch (clutch slipping, then locked, 2nd synchronizing and engaged).
    from dct_cosim.plants.dependencies import jacobian_pattern

    path = str(fmu())
    with zipfile.ZipFile(path) as archive:
        pattern = jacobian_pattern(archive.read("sources/model_kernel.c").decode())
    description = read_model_description(path)
    states = [d.variable.derivative.name for d in description.derivatives]
    assert pattern is not None and len(pattern) == len(states)
    assert sum(len(row) for row in pattern) < 0.2 * len(states) ** 2  # sparse: what makes compression pay
    time, inputs = launch_and_shift_inputs(stop=3.5)
    snapshots = []
    with FmuPlant(fmu(), DRIVELINE_INPUTS, states) as plant:
        plant.start()
        for k, row in enumerate(inputs):
            values = plant.step(row, 1e-3)
            if k in (400, 1100, 2000, 3100, 3400):
                snapshots.append((row, values))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    model = _exchange_model(path, description)
    n = len(states)
    pointer = ctypes.POINTER(ctypes.c_double)
    for row, values in snapshots:
        model.setReal([refs[name] for name in DRIVELINE_INPUTS if not name.startswith("gear_")],
                      [float(v) for name, v in zip(DRIVELINE_INPUTS, row, strict=True) if not name.startswith("gear_")])
        model.setInteger([refs["gear_odd"], refs["gear_even"]], [int(row[3]), int(row[4])])
        base = np.array(values, dtype=float)
        derivative = np.zeros(n)
        model.setContinuousStates(base.ctypes.data_as(pointer), n)
        model.getDerivatives(derivative.ctypes.data_as(pointer), n)
        for j in range(n):
            moved = base.copy()
            moved[j] += 1e-6 * max(1.0, abs(moved[j]))
            changed = np.zeros(n)
            model.setContinuousStates(moved.ctypes.data_as(pointer), n)
            model.getDerivatives(changed.ctypes.data_as(pointer), n)
            sensitive = {i for i in range(n) if changed[i] != derivative[i]}
            missing = [states[i] for i in sensitive if j not in pattern[i]]
            assert not missing, f"d({', '.join(missing)})/d({states[j]}) is outside the pattern"
    model.terminate()
    model.freeInstance()
