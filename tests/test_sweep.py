"""Sweeps on a Dask cluster and local processes, resume after a kill, up-front validation, calibration."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import dask_cluster

from dct_cosim.folders import OutputBusy
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.studies.calibrate import calibrate, load_problem
from dct_cosim.studies.executors import SweepError, evaluate
from dct_cosim.studies.sweep import load_sweep, read_table, run_sweep

GRID = SCENARIO_DIR / "sweeps" / "upshift_ramps.toml"


def _rows_by_run(table: Path) -> dict[int, dict]:
    return {int(row["run"]): {k: v for k, v in row.items() if k != "wall_s"} for row in read_table(table)}


def _cli(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dct_cosim.cli", *arguments], capture_output=True, text=True,
                          timeout=600)


def _assert_rows_are_the_runs_done_alone(table: Path) -> None:
    sweep = load_sweep(GRID)
    rows = _rows_by_run(table)
    assert sorted(rows) == list(range(len(sweep.runs)))
    for index, values in enumerate(sweep.runs):
        alone = evaluate(str(sweep.base), values)
        row = rows[index]
        assert row["status"] == alone["status"] == "ok", row["error"]
        for metric, value in alone.items():
            if metric in ("status", "error", "wall_s"):
                continue
            assert row[metric] == repr(value), metric  # exactly the same numbers


def test_a_sweep_and_a_calibration_on_a_dask_cluster_by_its_address_equal_the_local_ones(tmp_path, fmu):
    # as users run them: the CLI given the scheduler's address; every sweep row as the same run
    # done alone, the calibration's report as the same problem tuned by local workers, the
    # workers' FMU copies removed afterwards
    fmu()
    problem = tmp_path / "tune.toml"
    text = (SCENARIO_DIR / "tuning" / "upshift_1_2.toml").read_text()
    text = text.replace('base = "../upshift_1_2_short.toml"', f'base = "{SCENARIO_DIR / "upshift_1_2_short.toml"}"')
    problem.write_text(text.replace("max_generations = 6", "max_generations = 1").replace("population = 4",
                                                                                          "population = 2"))
    with dask_cluster(tmp_path) as (address, _):
        swept = _cli("sweep", str(GRID), "--scheduler", address, "--out", str(tmp_path / "cluster"))
        assert swept.returncode == 0, swept.stderr
        tuned = _cli("calibrate", str(problem), "--scheduler", address, "--out", str(tmp_path / "tuned_cluster"))
        assert tuned.returncode in (0, 1), tuned.stderr
        copies = list((tmp_path / "worker_tmp").rglob("modelDescription.xml"))
    _assert_rows_are_the_runs_done_alone(tmp_path / "cluster" / "sweep.csv")
    assert copies == []  # the workers freed their extracted FMUs
    assert (tmp_path / "cluster" / "sweep_front.png").stat().st_size > 0
    local = _cli("calibrate", str(problem), "--workers", "2", "--out", str(tmp_path / "tuned_local"))
    assert local.returncode == tuned.returncode, local.stderr
    reports = [json.loads((tmp_path / name / "focus_tuned.report.json").read_text())
               for name in ("tuned_cluster", "tuned_local")]
    for report in reports:
        for end in ("before", "after"):
            report[end]["metrics"].pop("wall_s")
    for key in ("evaluations", "before", "after"):
        assert reports[0][key] == reports[1][key], key  # the same runs, the same numbers


def test_a_worker_lost_in_the_middle_of_a_sweep_costs_only_its_runs(tmp_path, fmu):
    # two `dask worker` commands; one is killed (all its processes, no goodbye) once rows come in:
    # the cluster redoes the runs it held on the other, and every row is still the run done alone
    fmu()
    out = tmp_path / "lost"
    with dask_cluster(tmp_path, workers=2) as (address, workers):
        sweep = subprocess.Popen([sys.executable, "-m", "dct_cosim.cli", "sweep", str(GRID), "--scheduler", address,
                                  "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        table = out / "sweep.csv"
        deadline = time.time() + 300
        while time.time() < deadline and sweep.poll() is None:
            if table.exists() and len(table.read_text().splitlines()) >= 3:  # header and 2 runs
                break
            time.sleep(0.02)
        rows_at_kill = len(table.read_text().splitlines()) - 1
        os.killpg(workers[0].pid, signal.SIGKILL)
        _, stderr = sweep.communicate(timeout=600)
    assert sweep.returncode == 0, stderr
    assert rows_at_kill < len(load_sweep(GRID).runs)  # the kill came in the middle
    _assert_rows_are_the_runs_done_alone(table)


def test_killed_sweep_resumes_with_every_run_exactly_once(tmp_path, fmu):
    fmu()
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "dct_cosim.cli", "sweep", str(GRID), "--out", str(out), "--workers", "1"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    table = out / "sweep.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if table.exists() and len(table.read_text().splitlines()) >= 5:  # header and 4 runs
            break
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    partial = _rows_by_run(table)
    assert 4 <= len(partial) < 16
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(load_sweep(GRID), out, progress=False)
    run_sweep(load_sweep(GRID), out, resume=True, progress=False)
    runs = [int(row["run"]) for row in read_table(table)]
    assert sorted(runs) == list(range(16))  # each exactly once
    final = _rows_by_run(table)
    for index, row in partial.items():
        assert final[index] == row  # what finished before the kill was kept, not redone


def test_a_second_sweep_into_a_table_being_written_is_refused_naming_the_writer(tmp_path, fmu):
    # the table is held by the sweep writing it, whoever calls (the CLI holds the folder too)
    fmu()
    out = tmp_path / "busy"
    writer = subprocess.Popen([sys.executable, "-m", "dct_cosim.cli", "sweep", str(GRID), "--out", str(out),
                               "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (out / ".sweep.csv.lock").exists():
            time.sleep(0.02)
        with pytest.raises(OutputBusy, match=f"process {writer.pid}"):
            run_sweep(load_sweep(GRID), out, resume=True, progress=False)
    finally:
        writer.kill()
        writer.wait()


def test_a_run_whose_worker_died_is_a_failed_row_saying_so():
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    from dct_cosim.studies.executors import METRICS, _outcome, failed_row

    lost: Future = Future()
    lost.set_exception(BrokenProcessPool("A process in the process pool was terminated abruptly"))
    row = _outcome(lost, failed_row)
    assert row["status"] == "failed" and row["error"].startswith("lost: its worker died (BrokenProcessPool")
    assert set(METRICS) <= set(row)


@pytest.mark.parametrize("text, message", [
    ('base = "../upshift_1_2_short.toml"\n[parameters]\n"calibration.upshift.no_such_key" = { values = [1.0] }\n',
     "no value at 'upshift.no_such_key'"),
    ('base = "../upshift_1_2_short.toml"\ndesign = "random"\nruns = 4\n'
     '[parameters]\n"calibration.launch.pid.kp" = { min = 0.5, max = 0.1 }\n', "expected numbers min < max"),
    ('base = "../upshift_1_2_short.toml"\n[parameters]\n"calibration.power_on_upshift.inertia_phase_design_s" = '
     '{ values = [0.5, -1.0] }\n', "run 1"),
    ('base = "../nowhere.toml"\n[parameters]\n"calibration.launch.pid.kp" = { values = [0.1] }\n',
     "expected an existing scenario file"),
    ('base = "../battery"\n[parameters]\n"calibration.launch.pid.kp" = { values = [0.1] }\n',
     "battery is a folder"),
    ('base = "../upshift_1_2_short.toml"\n[parameters]\n"launch.pid.kp" = { values = [0.1] }\n',
     "expected a path starting with scenario., vehicle. or calibration."),
])
def test_malformed_sweep_fails_before_any_run(text, message, tmp_path):
    path = SCENARIO_DIR / "sweeps" / f"_tmp_{os.getpid()}_{abs(hash(text))}.toml"
    path.write_text(text)
    try:
        with pytest.raises(SweepError, match=message.replace("[", r"\[").replace(".", r"\.")):
            sweep = load_sweep(path)
            run_sweep(sweep, tmp_path / "out", progress=False)
        assert not (tmp_path / "out" / "sweep.csv").exists()
    finally:
        path.unlink()


def test_calibration_improves_a_poor_upshift_and_meets_the_criteria(tmp_path, fmu):
    fmu()
    calibration = (SCENARIO_DIR / "calibration" / "focus.toml").read_text()
    poor = (calibration
            .replace("off_going_torque_ratio = [[0.0, 1.15], [0.05, 1.0], [0.46, 0.0]]",
                     "off_going_torque_ratio = [[0.0, 1.15], [0.05, 1.0], [0.80, 0.0]]")
            .replace("on_coming_torque_ratio = [[0.0, 0.0], [0.46, 1.0]]",
                     "on_coming_torque_ratio = [[0.0, 0.0], [0.10, 1.0]]")
            .replace("inertia_phase_design_s = 0.62", "inertia_phase_design_s = 1.4"))
    assert poor != calibration
    (tmp_path / "poor.toml").write_text(poor)
    base = (SCENARIO_DIR / "upshift_1_2_short.toml").read_text()
    base = base.replace('vehicle = "vehicles/focus.toml"', f'vehicle = "{SCENARIO_DIR / "vehicles" / "focus.toml"}"')
    base = base.replace('calibration = "calibration/focus.toml"', 'calibration = "poor.toml"')
    (tmp_path / "base.toml").write_text(base)
    problem_text = (SCENARIO_DIR / "tuning" / "upshift_1_2.toml").read_text()
    problem_text = problem_text.replace('base = "../upshift_1_2_short.toml"', 'base = "base.toml"')
    problem_text = problem_text.replace("max_generations = 6", "max_generations = 4").replace("population = 4",
                                                                                              "population = 3")
    (tmp_path / "tune.toml").write_text(problem_text)
    report = calibrate(load_problem(tmp_path / "tune.toml"), tmp_path, workers=2)
    before, after = report["before"], report["after"]
    assert after["objective"] < before["objective"]
    poor_metrics = before["metrics"]
    assert (poor_metrics["completed"] != 1.0 or poor_metrics["torque_phase_min_output_torque_ratio"] < 0.2
            or not poor_metrics["shift_duration_s"] <= 1.3)  # the start really is poor
    metrics = after["metrics"]
    assert 0.8 <= metrics["shift_duration_s"] <= 1.3
    assert metrics["torque_phase_min_output_torque_ratio"] > 0.2
    assert metrics["engine_flare_rpm"] < 100
    assert (tmp_path / "poor.toml").read_text() == poor  # the input calibration is never overwritten
    tuned = load_scenario(tmp_path / "base.toml")
    written = Path(report["calibration_written"])
    assert written == tmp_path / "focus_tuned.toml" and written.exists()
    tuned_text = (tmp_path / "base.toml").read_text().replace('calibration = "poor.toml"',
                                                                 'calibration = "focus_tuned.toml"')
    (tmp_path / "tuned.toml").write_text(tuned_text)
    inertia_s = load_scenario(tmp_path / "tuned.toml").calibration.shifts["power_on_upshift"].inertia_s
    assert inertia_s == pytest.approx(after["values"][2])
    assert tuned.calibration.shifts["power_on_upshift"].inertia_s == 1.4


def test_a_sweep_with_a_rating_model_grades_every_run_and_the_cli_writes_the_grades(tmp_path, fmu):
    fmu()
    rating = tmp_path / "jury.toml"
    rating.write_text('source = "a test jury"\n[events.power_on_upshift.peak_jerk_mps3]\n'
                      'points = [[2.0, 9.0], [20.0, 2.0]]\n')
    text = GRID.read_text().replace('base = "../upshift_1_2_short.toml"',
                                    f'base = "{SCENARIO_DIR / "upshift_1_2_short.toml"}"')
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text('rating = "jury.toml"\n' + text)
    done = _cli("sweep", str(sweep_file), "--out", str(tmp_path / "out"), "--workers", "2")
    assert done.returncode == 0, done.stderr
    rows = read_table(tmp_path / "out" / "sweep.csv")
    assert rows and all(row["status"] == "ok" for row in rows)
    grades = [float(row["worst_grade"]) for row in rows]
    jerks = [float(row["event_peak_jerk_mps3"]) for row in rows]
    assert all(1.0 <= g <= 9.0 for g in grades) and all(j > 0.0 for j in jerks)
    # the grade follows the upshift's peak jerk through the transfer function
    worst = min(range(len(rows)), key=lambda k: grades[k])
    assert float(rows[worst]["shift_peak_jerk_mps3"]) == max(float(row["shift_peak_jerk_mps3"]) for row in rows)
    without = load_sweep(GRID)
    assert without.rating is None and evaluate(str(without.base), without.runs[0])["worst_grade"] != \
        evaluate(str(without.base), without.runs[0])["worst_grade"]  # unrated: nan


def test_a_calibration_that_maximises_a_grade_needs_a_rating_model(tmp_path):
    problem = (SCENARIO_DIR / "tuning" / "upshift_1_2.toml").read_text()
    problem = problem.replace('base = "../upshift_1_2_short.toml"',
                              f'base = "{SCENARIO_DIR / "upshift_1_2_short.toml"}"')
    problem = re.sub(r"^\[objective\].*$", "[objective]\nworst_grade = -1.0", problem, flags=re.M)
    assert "worst_grade = -1.0" in problem
    path = tmp_path / "problem.toml"
    path.write_text(problem)
    with pytest.raises(SweepError, match=r"objective.worst_grade': needs a rating model file \(key 'rating'\)"):
        load_problem(path)
    (tmp_path / "jury.toml").write_text('source = "x"\n[events.launch.kick_mps2]\npoints = [[0.0, 9.0]]\n')
    path.write_text('rating = "jury.toml"\n' + problem)
    with pytest.raises(SweepError, match=r"key 'rating': .*jury.toml: key 'events.launch.kick_mps2.points'"):
        load_problem(path)
    (tmp_path / "jury.toml").write_text('source = "x"\n[events.launch.kick_mps2]\npoints = [[0.0, 9.0], [1.0, 3.0]]\n')
    assert load_problem(path).rating is not None
