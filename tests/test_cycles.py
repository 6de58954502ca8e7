"""Drive cycles: the cycle files, the speed-following driver against analytic traces, the
tolerance-band metric, and WLTC class 3b and FTP-75 driven whole through the FMU."""

from __future__ import annotations

import math
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from dct_cosim.analysis.cycle_metrics import against_measured, economy, ftp75_composite
from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.cycles import (
    CYCLE_DIR,
    FUEL_DENSITY,
    MILE,
    US_GALLON,
    Cycle,
    CycleError,
    load_cycle,
    outside_band,
)
from dct_cosim.inputs.epa_records import EPA_DIR, find_test, load_test_records
from dct_cosim.inputs.scenario import ScenarioError, load_scenario
from dct_cosim.resources import SCENARIO_DIR

KMH = 1 / 3.6


def _cycle_file(tmp_path: Path, name: str, time: np.ndarray, speed_kmh: np.ndarray) -> Path:
    path = tmp_path / f"{name}.csv"
    path.write_text("# made by the test\ntime_s,speed_kmh\n" + "".join(f"{t},{v}\n" for t, v in zip(time, speed_kmh,
                                                                                                   strict=True)))
    return path


def _scenario(tmp_path: Path, cycle: Path, extra: str = "") -> Path:
    path = tmp_path / f"{cycle.stem}.toml"
    path.write_text(f'''name = "{cycle.stem}"
vehicle = "{SCENARIO_DIR / 'vehicles' / 'focus.toml'}"
calibration = "{SCENARIO_DIR / 'calibration' / 'focus.toml'}"
[driver]
cycle = "{cycle}"
{extra}''')
    return path


def test_bundled_cycles_have_their_regulatory_length_and_distance():
    expected = {"wltc3b": (1800, 23.27), "ftp75": (1874, 17.77), "nedc": (1179, 11.01), "us06": (600, 12.89),
                "hwfet": (765, 16.5)}
    for name, (duration, km) in expected.items():
        cycle = load_cycle(name)
        distance = float(np.trapezoid(cycle.speed, cycle.time) / 1000)
        assert cycle.duration_s == duration, name
        assert distance == pytest.approx(km, rel=0.01), name
        assert cycle.path.read_text().startswith("#")  # every file names where it comes from


def test_a_bad_cycle_is_named_with_its_file_and_key(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_kmh\n0,0\n1,5\n1,6\n")
    with pytest.raises(CycleError, match="bad.csv.*strictly increasing"):
        load_cycle(str(bad))
    unknown = _scenario(tmp_path, Path("wltc9"))
    with pytest.raises(ScenarioError, match=r"unknown.toml|wltc9.toml"):
        load_scenario(unknown)
    with pytest.raises(ScenarioError, match=r"key 'driver.cycle'.*no bundled cycle 'wltc9'"):
        load_scenario(unknown)
    both = _scenario(tmp_path, Path("nedc"), "throttle = [[0.0, 0.2]]\n")
    with pytest.raises(ScenarioError, match=r"key 'driver.cycle'.*either a cycle or throttle"):
        load_scenario(both)


def test_bundled_cycles_carry_their_regulation_phases():
    phases = {name: [(p.name, p.start, p.end) for p in load_cycle(name).phases]
              for name in ("ftp75", "us06", "wltc3b", "nedc", "hwfet")}
    assert phases["ftp75"] == [("cold_transient", 0, 505), ("stabilised", 505, 1369), ("hot_transient", 1369, 1874)]
    assert phases["us06"] == [("city", 0, 130), ("highway", 130, 495), ("city", 495, 600)]
    assert [p[0] for p in phases["wltc3b"]] == ["low", "medium", "high", "extra_high"]
    assert phases["wltc3b"][-1][2] == 1800 and phases["nedc"] == [("urban", 0, 780), ("extra_urban", 780, 1179)]
    assert phases["hwfet"] == []
    # the FTP's bag 3 is its bag 1 again (the hot start drives the same 505 s)
    ftp = load_cycle("ftp75")
    first, third = ftp.speed[(ftp.time >= 0) & (ftp.time <= 505)], ftp.speed[(ftp.time >= 1369) & (ftp.time <= 1874)]
    assert np.array_equal(first, third)


@pytest.mark.parametrize("line, message", [
    ("# phases: a 0-10, b 5-20", "'b 5-20' starts before 'a' ends"),
    ("# phases: a 0-10, b 20-10", "'b 20-10': expected a name and its start-end in s"),
    ("# phases: a zero-10", "'a zero-10': expected a name"),
    ("# phases: 1a 0-10", "'1a 0-10': expected a name"),
    ("# phases: a 0-10, b 10-99", "phase 'b' (10-99 s) lies outside the cycle's 0-30 s"),
])
def test_a_bad_phase_line_is_named(tmp_path, line, message):
    path = tmp_path / "phased.csv"
    path.write_text(f"{line}\ntime_s,speed_kmh\n0,0\n30,10\n")
    with pytest.raises(CycleError, match=re.escape(message)):
        load_cycle(str(path))


def test_the_ftp75_composite_of_the_epa_bags_is_the_epa_figure():
    """40 CFR 1066.605's weighting of the Elantra 1.6 T-GDI DCT's measured bags (35.17, 34.12 and
    38.99 mpg) gives the composite the EPA lists for that test (35.6 mpg, rounded to 0.1)."""
    record = find_test(load_test_records(EPA_DIR / "2022_test_cars_1.6_t-gdi.csv"), "CN7U1G6TD142F", "Federal fuel")
    assert record.bags_mpg == (35.1702, 34.1222, 38.9887)
    ftp = load_cycle("ftp75")
    phases = {}
    for phase, mpg in zip(ftp.phases, record.bags_mpg, strict=True):
        part = (ftp.time >= phase.start) & (ftp.time <= phase.end)
        km = float(np.trapezoid(ftp.speed[part], ftp.time[part])) / 1000
        fuel_kg = km / MILE / mpg * US_GALLON * FUEL_DENSITY
        phases[phase.name] = {**economy(km, fuel_kg), "complete": True}
        assert phases[phase.name]["mpg"] == pytest.approx(mpg, rel=1e-12)
    # the bags' lengths: 3.59, 3.86 and 3.59 miles (the UDDS is 7.45 miles)
    assert [round(p["distance_km"] / MILE, 2) for p in phases.values()] == [3.59, 3.86, 3.59]
    composite = ftp75_composite(phases)
    assert composite["complete"] and round(composite["mpg"], 1) == record.mpg == 35.6
    # the Elantra's measured cold start: bag 1 burns 10.9 % more per mile than bag 3
    assert composite["cold_start_extra_fuel"] == pytest.approx(38.9887 / 35.1702 - 1, rel=1e-9)
    assert composite["fuel_l_per_100km"] == pytest.approx(235.215 / composite["mpg"], rel=1e-4)
    assert not ftp75_composite({**phases, "hot_transient": {**phases["hot_transient"], "complete": False}})["complete"]


def test_a_cycle_is_held_against_the_car_s_measured_figures():
    measured = {"ftp75_mpg": 35.6, "ftp75_bag1_mpg": 35.1702, "ftp75_bag3_mpg": 38.9887, "hwfet_mpg": 51.9}
    highway = against_measured({"name": "hwfet", "mpg": 49.305, "phases": {}}, measured, "EPA test car list")
    assert highway == {"source": "EPA test car list",
                       "hwfet": {"model_mpg": 49.305, "measured_mpg": 51.9, "error": pytest.approx(-0.05)}}
    bags = {"cold_transient": {"mpg": 33.0}, "stabilised": {"mpg": 34.0}, "hot_transient": {"mpg": 38.0}}
    city = against_measured({"name": "ftp75", "mpg": 35.0, "phases": bags, "ftp75_composite": {"mpg": 35.0}},
                            measured, "EPA test car list")
    assert city["ftp75"]["model_mpg"] == 35.0 and city["ftp75"]["error"] == pytest.approx(35.0 / 35.6 - 1)
    assert set(city) == {"source", "ftp75", "bag1", "bag3"} and city["bag1"]["measured_mpg"] == 35.1702
    assert against_measured({"name": "us06", "mpg": 30.0, "phases": {}}, measured, "x") is None


def test_the_tolerance_band_counts_a_late_car_exactly():
    # a ramp at 1 m/s2: the band (+-2 km/h, +-1 s) lets a car lag by (2 + 3.6) / 3.6 = 1.56 s
    time = np.arange(0.0, 60.0, 0.01)
    trace_time = np.arange(0.0, 61.0)
    ramp = np.clip(trace_time - 10.0, 0.0, 30.0)          # m/s: 10 s still, 30 s ramp, then 30 m/s
    cycle = Cycle("ramp", Path("ramp.csv"), trace_time, ramp)
    inside = np.interp(time - 1.5, trace_time, ramp)
    late = np.interp(time - 1.6, trace_time, ramp)
    assert not np.any(outside_band(time, inside, cycle))
    share = float(np.mean(outside_band(time, late, cycle)))
    # the car is below the band's floor v(t - 1) - 2 km/h from t = 11 + 2/3.6 (the band's floor
    # leaves zero while the car still stands) to t = 41 + 0.6 - 2/3.6 (the car reaches the
    # floor of the steady 30 m/s)
    start, end = 11.0 + 2 / 3.6, 41.6 - 2 / 3.6
    assert share == pytest.approx((end - start) / 60.0, abs=0.002)


def test_the_driver_follows_a_constant_acceleration_ramp(tmp_path, fmu):
    time = np.arange(0.0, 41.0)
    speed = np.clip((time - 3.0) * 1.0 * 3.6, 0.0, 60.0)   # 1 m/s2 up to 60 km/h, then steady
    scenario = load_scenario(_scenario(tmp_path, _cycle_file(tmp_path, "ramp", time, speed)))
    with make_plant(fmu()) as plant:
        result = run(scenario, plant=plant, progress=False)
    metrics = compute_metrics(result)
    assert result.status == "ok", result.error
    follow = metrics["cycle"]
    assert follow["outside_tolerance_share"] == 0.0
    assert follow["trace_rms_error_kmh"] < 1.0 and follow["trace_max_error_kmh"] < 3.0
    steady = result.time > 30.0
    error = result.signal("vehicle_speed")[steady] / KMH - 60.0
    assert np.max(np.abs(error)) < 1.0


def test_the_driver_holds_a_steady_speed_up_a_grade(tmp_path, fmu):
    time = np.arange(0.0, 61.0)
    speed = np.clip((time - 3.0) * 3.6, 0.0, 50.0)
    road = "[road]\ngrade = [[0.0, 0.0], [20.0, 0.0], [25.0, 0.06]]\n"
    scenario = load_scenario(_scenario(tmp_path, _cycle_file(tmp_path, "hill", time, speed), road))
    with make_plant(fmu()) as plant:
        result = run(scenario, plant=plant, progress=False)
    assert result.status == "ok", result.error
    settled = result.time > 40.0
    error = result.signal("vehicle_speed")[settled] / KMH - 50.0
    assert np.max(np.abs(error)) < 1.0 and abs(float(np.mean(error))) < 0.3


def _drive(name: str) -> dict:
    result = run(load_scenario(SCENARIO_DIR / f"{name}.toml"), progress=False)
    metrics = compute_metrics(result)
    return {"status": result.status, "error": result.error, "metrics": metrics}


def test_wltc_and_ftp75_are_driven_within_the_tolerance_and_the_limits(fmu):
    fmu()
    with ProcessPoolExecutor(max_workers=2) as pool:  # the two 30-minute cycles side by side
        runs = dict(zip(("wltc3b", "ftp75"), pool.map(_drive, ("wltc3b", "ftp75")), strict=True))
    for name, outcome in runs.items():
        assert outcome["status"] == "ok", (name, outcome["error"])
        metrics = outcome["metrics"]
        cycle = metrics["cycle"]
        assert cycle["outside_tolerance_share"] <= 0.02, name
        assert all(s["completed"] for s in metrics["shifts"][:-1]), name
        assert all(s["duration_s"] <= 1.2 and s["peak_jerk_mps3"] <= 15.0 for s in metrics["shifts"]
                   if s["completed"]), name
        assert 650.0 <= metrics["min_engine_speed_rpm"] and metrics["max_engine_speed_rpm"] <= 6830.0, name
        assert abs(metrics["energy_J"]["imbalance_ratio"]) <= 1e-4, name
        # a 1.4 t car with a 2.0 L petrol engine: 4.5-8.5 l/100 km on these cycles
        assert 4.5 <= cycle["fuel_l_per_100km"] <= 8.5, name
        assert cycle["shifts"] > 100 and math.isfinite(cycle["co2_g_per_km"]), name
        # the phases account for the whole cycle: their distances and fuel add up to the cycle's
        phases = cycle["phases"].values()
        assert all(p["complete"] for p in phases), name
        assert sum(p["distance_km"] for p in phases) == pytest.approx(cycle["distance_km"], rel=1e-3), name
        assert sum(p["fuel_g"] for p in phases) == pytest.approx(cycle["fuel_g"], rel=1e-9), name
        assert cycle["mpg"] == pytest.approx(235.215 / cycle["fuel_l_per_100km"], rel=1e-4), name
    ftp = runs["ftp75"]["metrics"]["cycle"]
    bags = [ftp["phases"][name]["mpg"] for name in ("cold_transient", "stabilised", "hot_transient")]
    assert ftp["ftp75_composite"]["complete"] and min(bags) <= ftp["ftp75_composite"]["mpg"] <= max(bags)


def test_every_bundled_cycle_is_a_file_of_this_folder():
    assert {p.stem for p in CYCLE_DIR.glob("*.csv")} >= {"wltc3b", "ftp75", "nedc", "us06", "hwfet"}


def test_a_cycle_run_writes_its_summary_plot_and_light_files(tmp_path, capsys, fmu):
    from dct_cosim.cli import main

    fmu()
    time = np.arange(0.0, 21.0)
    speed = np.clip((time - 2.0) * 5.0, 0.0, 40.0)
    scenario = _scenario(tmp_path, _cycle_file(tmp_path, "short", time, speed))
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    summary = capsys.readouterr().out
    assert "short: " in summary and "outside the tolerance band" in summary and "l/100 km" in summary
    assert (out / "cycle.png").stat().st_size > 0 and (out / "timeseries.npz").exists()
    assert not (out / "timeseries.csv").exists()  # a cycle writes NPZ unless CSV is asked for
    assert not (out / "inputs.csv").exists()       # kept every 10 ms: not a replayable input file
    data = np.load(out / "timeseries.npz")
    assert data["time"][1] - data["time"][0] == pytest.approx(0.01)


def test_a_cycle_file_from_a_spreadsheet_reads_and_an_implausible_one_is_named(tmp_path):
    rows = "time_s,speed_kmh\r\n0,0\r\n10,30\r\n20,0\r\n"
    excel = tmp_path / "excel.csv"
    excel.write_bytes(b"\xef\xbb\xbf" + rows.encode())  # "CSV UTF-8": a BOM and CRLF line ends
    cycle = load_cycle(str(excel))
    assert list(cycle.time) == [0.0, 10.0, 20.0] and abs(max(cycle.speed) * 3.6 - 30.0) < 1e-9
    latin = tmp_path / "latin.csv"
    latin.write_bytes("# Zyklus f\xfcr M\xfcnchen\ntime_s,speed_kmh\n0,0\n1,1\n".encode("latin-1"))
    with pytest.raises(CycleError, match=r"latin.csv: not UTF-8"):
        load_cycle(str(latin))
    fast = tmp_path / "fast.csv"
    fast.write_text("time_s,speed_kmh\n0,0\n1,1e300\n")
    with pytest.raises(CycleError, match=r"fast.csv: row 3: 1e\+300 km/h is no speed"):
        load_cycle(str(fast))
    long = tmp_path / "long.csv"
    long.write_text("time_s,speed_kmh\n0,0\n3601,0\n")
    with pytest.raises(CycleError, match=r"long.csv: the cycle lasts 3601 s"):
        load_cycle(str(long))
