"""ASAM MDF4: runs written as MDF4, measured MDF4 logs compared and used as calibration targets."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from asammdf import MDF, Signal

from dct_cosim.analysis.compare import CompareError, align, compare, load_trace
from dct_cosim.cli import main
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.studies.calibrate import calibrate, load_problem

SHORT = SCENARIO_DIR / "upshift_1_2_short.toml"


def test_a_run_written_as_mdf4_reads_back_bit_for_bit_with_units_and_events(tmp_path, fmu):
    fmu()
    out = tmp_path / "drive"
    assert main(["run", str(SCENARIO_DIR / "whole_drive.toml"), "--out", str(out), "--quiet", "--no-plots",
                 "--format", "npz,mf4"]) == 0
    assert not (out / "timeseries.csv").exists()
    npz = np.load(out / "timeseries.npz")
    mdf = MDF(out / "timeseries.mf4")
    for name, unit in zip(npz["names"], npz["units"], strict=True):
        signal = mdf.get(str(name))
        assert signal.unit == str(unit), name
        assert np.array_equal(signal.timestamps, npz["time"]) and np.array_equal(signal.samples, npz[str(name)]), name
    events = [event.name for event in mdf.events]
    assert "shift 1-2 start" in events and "shift 1-2 inertia phase start" in events
    assert "shift 5-6 end (completed)" in events
    header = mdf.header.comment
    assert "vehicles/focus.toml sha256=" in header and "calibration/focus.toml sha256=" in header
    mdf.close()


def _measured_log(result, path, shift_s=0.0, noise=0.0, seed=1):
    """An MDF4 'vehicle log' from a run: two rates, vehicle units, a late start, sensor noise."""
    rng = np.random.default_rng(seed)
    time = result.time
    slow, fast = np.arange(0.0, time[-1], 0.010), np.arange(0.0, time[-1], 0.0025)

    def channel(name, grid, factor, unit, label):
        values = np.interp(grid, time, result.signal(name)) * factor
        values = values + noise * np.ptp(values) * rng.standard_normal(len(grid))
        return Signal(values, grid + shift_s, name=label, unit=unit)

    mdf = MDF(version="4.10")
    mdf.append([channel("engine_speed", slow, 30 / math.pi, "rpm", "EngSpd"),
                channel("output_shaft_torque", slow, 1.0, "Nm", "DrvShftTrq")], comment="10 ms")
    mdf.append([channel("vehicle_speed", fast, 3.6, "km/h", "VehSpd"),
                channel("clutch2_torque", fast, 1.0, "Nm", "Clutch2Trq")], comment="2.5 ms")
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


MAPPING = """[columns]
engine_speed = { channel = "EngSpd" }
output_shaft_torque = { channel = "DrvShftTrq" }
vehicle_speed = { channel = "VehSpd" }
clutch2_torque = { channel = "Clutch2Trq" }
"""


@pytest.fixture(scope="module")
def upshift(fmu):
    with make_plant(fmu()) as plant:
        return run(load_scenario(SHORT), plant=plant, progress=False)


def test_a_measured_mdf4_log_is_converted_resampled_aligned_and_compared(tmp_path, upshift):
    log = _measured_log(upshift, tmp_path / "log.mf4", shift_s=0.3, noise=0.002)
    mapping = tmp_path / "map.toml"
    mapping.write_text(MAPPING)
    sim = _result_trace(upshift)
    measured = load_trace(log, mapping)
    assert measured.time_of("vehicle_speed")[1] - measured.time_of("vehicle_speed")[0] == pytest.approx(0.0025)
    assert np.max(measured.signals["engine_speed"]) == pytest.approx(np.max(upshift.signal("engine_speed")), rel=0.01)
    signals = ["engine_speed", "vehicle_speed", "output_shaft_torque"]
    late = compare(sim, measured, signals)
    assert not late["passed"]  # 0.3 s late: the shift does not line up
    aligned = align(sim, measured, "clutch2_torque", 20.0)  # the on-coming clutch taking load: the shift start
    report = compare(sim, aligned, signals)
    assert report["passed"], report
    assert report["signals"]["engine_speed"]["rms_normalised"] < 0.01


def _result_trace(result):
    from dct_cosim.analysis.compare import Trace
    from dct_cosim.contract import OUTPUTS

    return Trace(result.scenario.name, result.time, {n: result.signal(n) for n in OUTPUTS})


def test_a_log_with_a_missing_channel_or_an_unknown_unit_gets_one_clear_error(tmp_path, upshift):
    log = _measured_log(upshift, tmp_path / "log.mf4")
    mapping = tmp_path / "map.toml"
    mapping.write_text(MAPPING.replace('"EngSpd"', '"EngineSpeed"'))
    with pytest.raises(CompareError, match=r"log.mf4: no channel 'EngineSpeed' \(for engine_speed\)"):
        load_trace(log, mapping)
    odd = MDF(version="4.10")
    grid = np.arange(0.0, 1.0, 0.01)
    odd.append([Signal(grid, grid, name="EngSpd", unit="furlong/fortnight")])
    odd.save(tmp_path / "odd.mf4", overwrite=True)
    odd.close()
    mapping.write_text('[columns]\nengine_speed = { channel = "EngSpd" }\n')
    with pytest.raises(CompareError, match=r"odd.mf4: channel 'EngSpd': unit 'furlong/fortnight' cannot be converted"):
        load_trace(tmp_path / "odd.mf4", mapping)
    (tmp_path / "broken.mf4").write_bytes(b"not an mdf file at all")
    with pytest.raises(CompareError, match="broken.mf4: not a readable MDF file"):
        load_trace(tmp_path / "broken.mf4", mapping)


def test_a_calibration_fitted_to_a_measured_log_recovers_the_calibration_it_came_from(tmp_path, fmu):
    fmu()
    true_value = 0.80  # the bundled calibration has 0.65
    scenario = load_scenario(SHORT, {"calibration.power_on_upshift.inertia_phase_design_s": true_value})
    with make_plant(fmu()) as plant:
        measured = run(scenario, plant=plant, progress=False)
    _measured_log(measured, tmp_path / "car.mf4", noise=0.002)
    (tmp_path / "map.toml").write_text(MAPPING)
    (tmp_path / "fit.toml").write_text(f'''base = "{SHORT}"
output = "fitted.toml"
seed = 3
max_generations = 5
population = 4
[parameters]
"power_on_upshift.inertia_phase_design_s" = {{ min = 0.5, max = 1.0 }}
[objective]
fit_error = 1.0
[target]
log = "car.mf4"
map = "map.toml"
signals = ["engine_speed", "output_shaft_torque"]
''')
    report = calibrate(load_problem(tmp_path / "fit.toml"), tmp_path / "out")
    fitted = report["after"]["values"][0]
    assert abs(fitted - true_value) < 0.03, report["after"]
    assert report["after"]["metrics"]["fit_error"] < 0.5 * report["before"]["metrics"]["fit_error"]


def test_a_sweep_reports_the_fit_to_a_measured_log(tmp_path, fmu):
    fmu()
    scenario = load_scenario(SHORT, {"calibration.power_on_upshift.inertia_phase_design_s": 0.8})
    with make_plant(fmu()) as plant:
        _measured_log(run(scenario, plant=plant, progress=False), tmp_path / "car.mf4")
    (tmp_path / "map.toml").write_text(MAPPING)
    (tmp_path / "sweep.toml").write_text(f'''base = "{SHORT}"
design = "grid"
[parameters]
"calibration.power_on_upshift.inertia_phase_design_s" = {{ values = [0.6, 0.7, 0.8, 0.9] }}
[target]
log = "car.mf4"
map = "map.toml"
signals = ["engine_speed"]
''')
    from dct_cosim.studies.sweep import load_sweep, read_table, run_sweep

    rows = read_table(run_sweep(load_sweep(tmp_path / "sweep.toml"), tmp_path / "out", progress=False))
    best = min(rows, key=lambda r: float(r["fit_error"]))
    assert float(best["calibration.power_on_upshift.inertia_phase_design_s"]) == 0.8 and float(best["fit_error"]) < 1e-3


def test_compare_reads_a_result_folder_whatever_format_it_was_written_in(tmp_path, fmu, capsys):
    fmu()
    scenario = str(SCENARIO_DIR / "upshift_1_2_short.toml")
    folders = {}
    for form in ("npz", "csv", "mf4"):
        folders[form] = tmp_path / form
        assert main(["run", scenario, "--out", str(folders[form]), "--format", form, "--no-plots", "--quiet"]) == 0
        assert {p.name for p in folders[form].glob("timeseries.*")} == {f"timeseries.{form}"}
    for first, second in (("npz", "csv"), ("csv", "mf4"), ("mf4", "npz")):
        assert main(["compare", str(folders[first]), str(folders[second]), "--out", str(tmp_path / "cmp")]) == 0
        trace = load_trace(folders[first])
        assert np.array_equal(trace.signals["engine_speed"], load_trace(folders[second]).signals["engine_speed"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(CompareError, match="a folder without timeseries"):
        load_trace(tmp_path / "empty")


def test_a_mapping_file_is_checked_key_by_key(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text("t,rpm,kmh\n0,800,0\n0.1,900,1\n0.2,1000,2\n")
    mapping = tmp_path / "map.toml"
    for text, message in (
            ('time = "t"\n[columns]\nengine_sped = "rpm"\n', "no signal 'engine_sped' (did you mean 'engine_speed'?)"),
            ('time = "t"\ntime_scal = 0.001\n[columns]\nengine_speed = "rpm"\n', "unknown key 'time_scal'"),
            ('time = "t"\n[columns]\nengine_speed = { column = "rpm", scael = 2 }\n', "columns.engine_speed")):
        mapping.write_text(text)
        with pytest.raises(CompareError, match=re.escape(message)):
            load_trace(log, mapping)
    mapping.write_text('time = "t"\n[columns]\nengine_speed = "rpm"\nclutch_input_speed = "rpm"\n')
    capsys.readouterr()
    trace = load_trace(log, mapping)  # allowed (one sensor for two shafts that turn together), but said
    assert set(trace.signals) == {"engine_speed", "clutch_input_speed"}
    assert "column 'rpm' is mapped to 2 model signals (engine_speed, clutch_input_speed)" in capsys.readouterr().err
    mapping.write_text('time = "t"\n[columns]\nengine_speed = { channel = "EngSpd" }\n')
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.array([800.0, 900.0]), np.array([0.0, 0.1]), name="EngSpd", unit="rpm")])
    mdf.save(tmp_path / "log.mf4", overwrite=True)
    mdf.close()
    with pytest.raises(CompareError, match=re.escape("unknown key 'time' (an MDF4 channel has its own time base)")):
        load_trace(tmp_path / "log.mf4", mapping)


def test_an_mdf4_log_with_nan_or_text_samples_is_named_by_file_and_channel(tmp_path):
    mapping = tmp_path / "map.toml"
    mapping.write_text('[columns]\nengine_speed = { channel = "EngSpd" }\n')
    for label, samples, message in (("nan", np.array([800.0, np.nan, 900.0]), "has 1 non-finite samples"),
                                    ("text", np.array([b"a", b"b", b"c"]), "values, not numbers")):
        mdf = MDF(version="4.10")
        mdf.append([Signal(samples, np.array([0.0, 0.1, 0.2]), name="EngSpd", unit="rpm",
                           encoding="utf-8" if label == "text" else None)])
        log = tmp_path / f"{label}.mf4"
        mdf.save(log, overwrite=True)
        mdf.close()
        with pytest.raises(CompareError, match=rf"{label}.mf4: channel 'EngSpd' \(for engine_speed\).*{message}"):
            load_trace(log, mapping)


def test_a_channel_in_two_groups_is_picked_by_group_or_its_groups_are_named(tmp_path):
    mdf = MDF(version="4.10")
    for rate, factor in ((0.01, 1.0), (0.001, 2.0)):  # two rasters of one channel name
        grid = np.arange(0.0, 0.1, rate)
        mdf.append([Signal(factor * (800.0 + grid), grid, name="EngSpd", unit="rpm")])
    log = tmp_path / "rasters.mf4"
    mdf.save(log, overwrite=True)
    mdf.close()
    mapping = tmp_path / "map.toml"
    mapping.write_text('[columns]\nengine_speed = { channel = "EngSpd" }\n')
    with pytest.raises(CompareError, match=re.escape("'EngSpd' (for engine_speed) is in 2 groups; map one of "
                                                     "'EngSpd[group 0]', 'EngSpd[group 1]'")):
        load_trace(log, mapping)
    mapping.write_text('[columns]\nengine_speed = { channel = "EngSpd[group 1]" }\n')
    trace = load_trace(log, mapping)
    assert len(trace.signals["engine_speed"]) == 100
    assert trace.signals["engine_speed"][0] == pytest.approx(2 * 800.0 * math.pi / 30)
