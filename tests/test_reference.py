"""The FMU against the independent reference plant (the paper's equations) and its golden traces."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from fmpy import read_csv, simulate_fmu

from dct_cosim.analysis.compare import Trace, compare
from dct_cosim.analysis.golden import CASES, GOLDEN_DIR, SIGNALS
from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.contract import OUTPUTS
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.plants.reference import ReferencePlant
from dct_cosim.resources import SCENARIO_DIR

PAPER_SCENARIOS = ["launch", "creep", "uphill_tow_launch", "upshift_1_2", "downshift_5_4"]
SPEEDS = ["engine_speed", "clutch_input_speed", "output_shaft_speed", "wheel_speed", "vehicle_speed"]


@pytest.fixture(scope="module")
def fmu_plant(fmu):
    with make_plant(fmu()) as plant:
        yield plant


def _trace(result) -> Trace:
    return Trace(result.scenario.name, result.time, {name: result.signal(name) for name in OUTPUTS})


def _constant_friction(scenario) -> None:
    """The paper's clutch torque P*C*mu has a constant mu: the FMU's mu(T, slip) table made flat."""
    for name in scenario.vehicle.parameters:
        if ".friction.values[" in name:
            scenario.plant_overrides[name] = scenario.vehicle.parameters[name.split(".")[0] + ".mu_ref"]


# How close the two plants are: the same equations integrated two ways (the FMU's implicit solver
# with error control, the reference's fixed-step numpy), so they differ by integration error only.
# Measured over the five cases: speeds within 1.3e-3 of range RMS and 7.3e-3 at most (the 5-4
# downshift, through its rev match), shift phases within 2 ms (two steps), each clutch's energy
# within 0.6 %. The bands are about three times those: a plant with 3 % more mass or 10 % more
# engine inertia is outside them.
SPEED_BAND = {"rms": 0.004, "max": 0.02}  # of the signal's range
SHIFT_TIMING_S = 0.005
CLUTCH_ENERGY = 0.02  # of the clutch's energy in the run


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_fmu_agrees_with_the_reference_model(name, fmu_plant):
    scenario = load_scenario(SCENARIO_DIR / f"{name}.toml")
    _constant_friction(scenario)
    fmu_run = run(scenario, plant=fmu_plant, progress=False)
    reference_run = run(scenario, plant=ReferencePlant(scenario.vehicle.parameters), progress=False)
    assert fmu_run.status == reference_run.status == "ok"
    report = compare(_trace(fmu_run), _trace(reference_run), SPEEDS, {name: SPEED_BAND for name in SPEEDS})
    assert report["passed"], {k: (v["rms_normalised"], v["max_normalised"]) for k, v in report["signals"].items()}
    fmu_metrics, reference_metrics = compute_metrics(fmu_run), compute_metrics(reference_run)
    assert len(fmu_metrics["shifts"]) == len(reference_metrics["shifts"])
    for a, b in zip(fmu_metrics["shifts"], reference_metrics["shifts"], strict=True):
        for key in ("start_s", "torque_phase_s", "inertia_phase_s", "duration_s"):
            assert abs(a[key] - b[key]) <= SHIFT_TIMING_S, (key, a[key], b[key])
    total = fmu_metrics["clutch1_energy_J"] + fmu_metrics["clutch2_energy_J"]
    for key in ("clutch1_energy_J", "clutch2_energy_J"):
        # a clutch that takes almost no energy in the run is held to a share of the run's total
        allowed = max(CLUTCH_ENERGY * fmu_metrics[key], 0.002 * total)
        difference = abs(fmu_metrics[key] - reference_metrics[key])
        assert difference <= allowed, (key, fmu_metrics[key], reference_metrics[key])


def test_reference_plant_conserves_energy_in_a_launch_and_shift():
    scenario = load_scenario(SCENARIO_DIR / "upshift_1_2.toml")
    result = run(scenario, plant=ReferencePlant(scenario.vehicle.parameters), progress=False)
    assert abs(compute_metrics(result)["energy_J"]["imbalance_ratio"]) < 1e-3


@pytest.mark.parametrize("case", CASES)
def test_golden_traces_replayed_in_simulate_fmu(case, fmu):
    # a regression check: the traces were recorded by this code (dct_cosim.analysis.golden), so this holds the
    # FMU to its own earlier numbers; the agreement with the paper's equations above validates it
    inputs = read_csv(str(GOLDEN_DIR / f"{case}_in.csv"))
    reference = read_csv(str(GOLDEN_DIR / f"{case}_ref.csv"))
    tolerances = tomllib.loads((GOLDEN_DIR / "tolerances.toml").read_text())
    step = float(inputs["time"][1] - inputs["time"][0])
    start = {name: float(inputs[name][0]) for name in ("gear_odd", "gear_even")}
    start.update(json.loads((GOLDEN_DIR / f"{case}_start.json").read_text()))
    result = simulate_fmu(str(fmu()), start_values=start, input=inputs, output=SIGNALS, step_size=step,
                          output_interval=step, stop_time=float(inputs["time"][-1]))
    for name in SIGNALS:
        replay = np.interp(reference["time"], result["time"], result[name])
        scale = np.ptp(reference[name]) or 1.0
        band = tolerances["signals"].get(name, tolerances["default"])
        assert np.max(np.abs(replay - reference[name])) <= band * scale, name


def test_compare_reads_a_measured_log_through_a_column_mapping(tmp_path, fmu_plant):
    from dct_cosim.analysis.compare import load_trace

    scenario = load_scenario(SCENARIO_DIR / "launch.toml")
    result = run(scenario, plant=fmu_plant, progress=False)
    model = _trace(result)
    rpm = 30 / np.pi
    # a "test-vehicle log": its own column names and units, sampled at 10 ms
    rows = slice(0, None, 10)
    log = np.column_stack([result.time[rows], result.signal("engine_speed")[rows] * rpm,
                           result.signal("vehicle_speed")[rows] * 3.6])
    (tmp_path / "log.csv").write_text("t_s,EngSpd_rpm,VehSpd_kmh\n" + "\n".join(",".join(f"{v:.9g}" for v in r)
                                                                              for r in log) + "\n")
    (tmp_path / "map.toml").write_text(f'time = "t_s"\n[columns]\n'
                                       f'engine_speed = {{ column = "EngSpd_rpm", scale = {1 / rpm!r} }}\n'
                                       f'vehicle_speed = {{ column = "VehSpd_kmh", scale = {1 / 3.6!r} }}\n')
    measured = load_trace(tmp_path / "log.csv", tmp_path / "map.toml")
    report = compare(model, measured, ["engine_speed", "vehicle_speed"])
    assert report["passed"] and report["signals"]["engine_speed"]["max_normalised"] < 0.01
    shifted = Trace("late", measured.time + 0.3, measured.signals)  # a log 0.3 s late does not pass
    assert not compare(model, shifted, ["engine_speed", "vehicle_speed"])["passed"]
