"""Random drives (drives.py): seeded drives on both cores held to the invariants and the battery's
criteria, drives drawn by hypothesis whose verdict must agree with what their time series show,
and the drives that once failed kept as regression scenarios (scenarios/drives)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.cli import main
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.inputs.vehicle import load_vehicle
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.studies.random_drives import (
    START_SPEEDS_KMH,
    Drive,
    DriveRanges,
    Move,
    draw_drive,
    drive_document,
    judge_drive,
    random_drive,
    recorded_violations,
    run_drives,
    violations,
    write_drive,
)

CI_DRIVES = 40
REGRESSIONS = sorted((SCENARIO_DIR / "drives").glob("*.toml"))


def test_forty_random_drives_on_both_cores_hold_up(fmu):
    fmu()
    outcomes = list(run_drives(list(range(CI_DRIVES)), jobs=2))
    assert len(outcomes) == CI_DRIVES
    failed = {o.seed: o.violations for o in outcomes if o.violations}
    assert not failed, failed


# The production cars on the same seeds, each with the calibration dct-cosim design-schedule made from
# its data: the drives they may fail, as the runs give them now (the Elantra's: two full-pedal 1-2
# upshifts of 1.23 s against the battery's 1.2 s, with 501 and 747 kg aboard up 11 and 8 %; on 300 fresh
# seeds 289 pass, the paper's car 297).
PRODUCTION_CARS = {"focus_2012_dps6": 0, "elantra_2022_7dct": 2}


@pytest.mark.parametrize("car", sorted(PRODUCTION_CARS))
def test_the_production_cars_random_drives_hold_up_on_their_designed_calibrations(fmu, car):
    vehicle = SCENARIO_DIR / "vehicles" / f"{car}.toml"
    fmu(load_vehicle(vehicle).gearbox.model)
    outcomes = list(run_drives(list(range(CI_DRIVES)), jobs=2, vehicle=str(vehicle),
                               calibration=str(SCENARIO_DIR / "calibration" / f"{car}.toml")))
    failed = {o.seed: o.violations for o in outcomes if o.violations}
    assert len(outcomes) == CI_DRIVES and len(failed) <= PRODUCTION_CARS[car], failed


def test_a_drive_is_the_same_scenario_for_the_same_seed_and_loads():
    first, again = random_drive(17), random_drive(17)
    assert first == again and random_drive(18) != first
    with tempfile.TemporaryDirectory() as folder:
        scenario = load_scenario(write_drive(first, Path(folder) / "d.toml"))
    assert scenario.duration_s == 25.0 and len(scenario.throttle) > 2


def test_the_drives_cover_what_drivers_do():
    drives = [draw_drive(seed) for seed in range(300)]
    assert any(d.start_gear == -1 for d in drives)                          # parking in reverse
    assert {d.start_gear for d in drives if d.start_speed_kmh > 0} == set(START_SPEEDS_KMH)
    moves = [m for d in drives for m in d.moves]
    assert any(m.brake and m.level > 2000 for m in moves) and any(not m.brake and m.level == 1.0 for m in moves)
    ranges = DriveRanges()
    assert min(d.grade for d in drives) < 0.8 * ranges.grade[0] and max(d.grade for d in drives) > 0.8 * ranges.grade[1]
    # the engine from a winter morning's to a warm one's, drawn apart from the driver: a seed drives
    # the same whatever the engine's range, and its scenario starts the engine at that temperature
    temperatures = [d.engine_temperature_C for d in drives]
    assert min(temperatures) < -15.0 and max(temperatures) > 85.0 and sum(t < 20.0 for t in temperatures) > 60
    warm = DriveRanges(engine_temperature_C=(90.0, 90.0))
    assert all(draw_drive(seed, warm).moves == d.moves and draw_drive(seed, warm).grade == d.grade
               for seed, d in enumerate(drives[:50]))
    with tempfile.TemporaryDirectory() as folder:
        scenario = load_scenario(write_drive(random_drive(5), Path(folder) / "d.toml"))
    start = 273.15 + round(drives[5].engine_temperature_C, 1)
    assert scenario.parameters["engineCooling.T_start"] == pytest.approx(start)


@st.composite
def drives(draw) -> Drive:
    """Drives of the same kind as draw_drive's and wider (grades to 25 %, a trailer's mass),
    which hypothesis shrinks to the fewest, smallest moves that still show a failure."""
    count = draw(st.integers(1, 8))
    moves = tuple(Move(draw(st.floats(0.2, 9.0)), draw(st.floats(0.1, 0.8)), brake,
                       draw(st.floats(200.0, 3000.0)) if brake else draw(st.floats(0.0, 1.0)))
                  for brake in draw(st.lists(st.booleans(), min_size=count, max_size=count)))
    gear = draw(st.sampled_from([1, 1, 1, 2, 3, 4, 5, 6, -1]))
    speed = draw(st.floats(*START_SPEEDS_KMH[gear])) if gear > 1 else 0.0
    if gear == -1:
        moves = tuple(Move(m.time_s, m.length_s, m.brake, min(m.level, 0.35) if not m.brake else m.level)
                      for m in moves)
    return Drive(moves, draw(st.floats(-0.1, 0.25)), draw(st.floats(0.0, 1500.0)), gear, speed, 10.0)


@pytest.fixture(scope="module")
def plant(fmu):
    with make_plant(fmu()) as instance:
        yield instance


def _verdict_holds(drive: Drive, plant) -> None:
    """A run that says ok shows no drive-off in a gear above 2nd and no facing past the limit, and
    its energy account closes; one that does not says why."""
    with tempfile.TemporaryDirectory() as folder:
        scenario = load_scenario(write_drive(drive_document(drive, "property"), Path(folder) / "p.toml"))
    result = run(scenario, plant=plant, progress=False)
    if result.status == "ok":
        assert recorded_violations(result) == []
        assert abs(compute_metrics(result)["energy_J"]["imbalance_ratio"]) <= 1e-4
    else:
        assert result.error


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(drive=drives())
def test_no_drive_says_ok_while_its_time_series_shows_a_broken_invariant(drive, plant):
    # whatever the drive (new ones every run), the verdict can be trusted
    _verdict_holds(drive, plant)


# the seed hypothesis derived from the property test's source while it was derandomized: the same
# twelve drives it ran then
FIRST_SEED = int("14526449693396597449535135916202089699677738393239219532243115754960718469293309250"
                 "334390875201709300674155557876429")


@seed(FIRST_SEED)
@settings(max_examples=12, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(drive=drives())
def test_the_drives_the_property_was_first_held_to_still_hold_it(drive, plant):
    # the fixed set of twelve the property test ran before it drew new drives, kept as regressions
    _verdict_holds(drive, plant)


@pytest.mark.parametrize("path", REGRESSIONS, ids=[p.stem for p in REGRESSIONS])
def test_a_drive_that_once_failed_holds_up(path, plant):
    result = run(load_scenario(path), plant=plant, progress=False)
    assert violations(result, compute_metrics(result)) == []


def test_the_regression_drives_are_there():
    assert len(REGRESSIONS) >= 8


def test_the_cli_runs_random_drives_and_keeps_the_failures(tmp_path, fmu, capsys):
    # a calibration whose monitor allows a clutch 0.2 kJ an engagement: every drive that engages a
    # clutch fails, is counted, and is kept as a scenario that fails again when run
    fmu()
    strict = tmp_path / "strict.toml"
    text = (SCENARIO_DIR / "calibration" / "focus.toml").read_text()
    strict.write_text(text.replace("engagement_energy_kJ = 150.0", "engagement_energy_kJ = 0.2"))
    out = tmp_path / "drives"
    code = main(["drives", "--count", "3", "--duration", "4", "--workers", "2", "--out", str(out), "--quiet",
                 "--calibration", str(strict)])
    printed = capsys.readouterr().out
    report = json.loads((out / "drives.json").read_text())
    assert report["drives"] == 3 and report["failed"] >= 2 and code == 1
    assert f"{3 - report['failed']} of 3 random drives ok" in printed
    kept = sorted(out.glob("*.toml"))
    failed = [o for o in report["outcomes"] if o["violations"]]
    assert len(kept) == len(failed) == report["failed"]
    for path in kept:  # each failure, run again from its file, fails as it did
        again = run(load_scenario(path), progress=False)
        assert again.status == "failed" and "engagement" in again.error, (path.name, again.error)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "mine.txt").write_text("keep")
    assert main(["drives", "--count", "1", "--out", str(tmp_path / "other")]) == 2  # not a drives folder
    assert (tmp_path / "other" / "mine.txt").read_text() == "keep"


def test_the_random_drives_run_on_any_car_through_the_cli(tmp_path, fmu):
    fmu()
    car = SCENARIO_DIR / "vehicles" / "focus_2012_dps6.toml"
    outcome = judge_drive(9800, DriveRanges(duration_s=3.0), vehicle=str(car))
    assert outcome.document["vehicle"] == str(car) and outcome.status == "ok"
    out = tmp_path / "dps6"
    done = subprocess.run([sys.executable, "-m", "dct_cosim", "drives", "--count", "2", "--first", "9800",
                           "--duration", "4", "--workers", "2", "--vehicle", str(car), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    report = json.loads((out / "drives.json").read_text())
    assert done.returncode == (1 if report["failed"] else 0), done.stderr  # the exit says what the report does
    assert report["drives"] == 2 and report["vehicle"] == str(car.resolve())
    assert report["calibration"].endswith("calibration/focus.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(car.read_text().replace('"vehicle.m" = 1473.9', '"vehicle.m" = "heavy"'))
    done = subprocess.run([sys.executable, "-m", "dct_cosim", "drives", "--count", "1", "--vehicle", str(bad),
                           "--out", str(tmp_path / "none")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "bad.toml: key 'plant.vehicle.m'" in done.stderr, done.stderr
    assert not (tmp_path / "none").exists()


def test_each_drive_reports_its_worst_event_by_peak_jerk_or_by_grade_with_a_rating_model(tmp_path, fmu):
    fmu()
    out = tmp_path / "drives"
    done = subprocess.run([sys.executable, "-m", "dct_cosim", "drives", "--count", "2", "--first", "9700",
                           "--duration", "8", "--workers", "2", "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    report = json.loads((out / "drives.json").read_text())
    assert done.returncode == (1 if report["failed"] else 0), done.stderr
    unrated = {o["seed"]: o["worst_event"] for o in report["outcomes"]}
    assert all(event is not None and event["grade"] is None and event["peak_jerk_mps3"] > 0.0
               for event in unrated.values())
    rating = tmp_path / "jury.toml"
    rating.write_text('source = "a test"\n[events.shift.peak_jerk_mps3]\npoints = [[0.0, 10.0], [200.0, 1.0]]\n'
                      '[events.launch.peak_jerk_mps3]\npoints = [[0.0, 10.0], [200.0, 1.0]]\n')
    graded = subprocess.run([sys.executable, "-m", "dct_cosim", "drives", "--count", "2", "--first", "9700",
                             "--duration", "8", "--workers", "2", "--out", str(tmp_path / "graded"), "--quiet",
                             "--rating", str(rating)], capture_output=True, text=True, timeout=300)
    assert graded.returncode == done.returncode, graded.stderr
    for outcome in json.loads((tmp_path / "graded" / "drives.json").read_text())["outcomes"]:
        event = outcome["worst_event"]
        assert event["limited_by"] == "peak_jerk_mps3"
        assert event["grade"] == pytest.approx(10.0 - 9.0 * event["peak_jerk_mps3"] / 200.0, abs=0.01)
