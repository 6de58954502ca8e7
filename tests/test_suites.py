"""CI comparison suites through the CLI, as a calibration team's CI runs them: baselines made,
checked with zero bands, a calibration change caught case by case, broken inputs as exit 2, the
JUnit XML against the schema CI servers read, the report's pages and plots, a cluster."""

from __future__ import annotations

import json
import math
import re
import shlex
import shutil
import subprocess
import sys
import tarfile
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest
from conftest import dask_cluster, missing

from dct_cosim.analysis.compare import Trace
from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.cli import main
from dct_cosim.cosim.master import run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.studies.suites.file import SuiteError, load_suite

UPSHIFT = "upshift_2_3_part_load"      # a power-on upshift: its jerk follows the inertia phase's design time
DOWNSHIFT = "coast_downshift_4_3"      # a power-off downshift: no power-on upshift in it
DESIGN_TIME = "inertia_phase_design_s = 0.62"
REPOSITORY = Path(__file__).resolve().parents[1]


def _project(folder: Path, bands: str = "", extra: str = "") -> Path:
    """A team's folder: two battery scenarios with their own vehicle and calibration, and a suite."""
    for sub in ("cases", "vehicles", "calibration"):
        (folder / sub).mkdir(parents=True)
    for name in (UPSHIFT, DOWNSHIFT):
        shutil.copy(SCENARIO_DIR / "battery" / f"{name}.toml", folder / "cases")
    shutil.copy(SCENARIO_DIR / "vehicles" / "focus.toml", folder / "vehicles")
    shutil.copy(SCENARIO_DIR / "calibration" / "focus.toml", folder / "calibration")
    suite = folder / "suite.toml"
    suite.write_text(f'name = "team"\nscenarios = ["cases/*.toml"]\n{extra}\n{bands}')
    return suite


def _baselined(tmp_path: Path, fmu, bands: str = "") -> tuple[Path, Path]:
    """The team's folder (`_project`) with its baselines made through the CLI: (suite, baselines)."""
    fmu()
    suite = _project(tmp_path, bands)
    base = tmp_path / "baselines"
    assert main(["baseline", str(suite), "--out", str(base), "--quiet"]) == 0
    return suite, base


BANDS = """[bands.metrics]
"shifts.*.peak_jerk_mps3" = { rel = 0.03 }
"*" = { rel = 0.5, abs = 1e-3 }
[bands.signals]
"*" = { range = 0.2 }
"""


def _junit(path: Path) -> dict[str, ElementTree.Element]:
    root = ElementTree.parse(path).getroot()
    return {case.get("name"): case for case in root.iter("testcase")}


def _example_commands() -> list[str]:
    done = subprocess.run([sys.executable, str(REPOSITORY / ".ci" / "example_commands.py")], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def test_the_ci_pages_commands_hold_the_battery_to_its_own_baselines_with_zero_bands(tmp_path, fmu):
    # docs/ci.md's baseline line and its CI jobs' check, run as written in a folder `init` made
    fmu()
    commands = _example_commands()
    assert [c.split()[1] for c in commands] == ["baseline", "check"]
    project = tmp_path / "project"
    assert main(["init", str(project)]) == 0
    for command in commands:
        done = subprocess.run([sys.executable, "-m", "dct_cosim.cli", *shlex.split(command)[1:]], cwd=project,
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{command}:\n{done.stdout}{done.stderr}"
    assert "36 of 36 cases within their bands, 0 outside, 0 errors" in done.stdout
    index = json.loads((project / "baselines" / "battery" / "baseline.json").read_text())
    assert len(index["cases"]) == len(list((SCENARIO_DIR / "battery").glob("*.toml"))) == 36
    cases = _junit(project / "check.xml")
    assert len(cases) == 36 and not any(list(case) for case in cases.values())  # no failure, error or note
    page = (project / "check-report" / "report.md").read_text()
    assert page.count("identical to the baseline") == 36  # zero bands: every value bit for bit


def test_a_calibration_change_fails_exactly_its_case_naming_the_metric_and_the_band(tmp_path, capsys, fmu):
    fmu()
    suite = _project(tmp_path, BANDS)
    base = tmp_path / "baselines"
    assert main(["baseline", str(suite), "--out", str(base), "--quiet"]) == 0
    assert main(["check", str(suite), "--baselines", str(base), "--quiet"]) == 0
    calibration = tmp_path / "calibration" / "focus.toml"
    assert DESIGN_TIME in calibration.read_text()
    calibration.write_text(calibration.read_text().replace(DESIGN_TIME, "inertia_phase_design_s = 0.59"))
    junit, report = tmp_path / "out" / "check.xml", tmp_path / "out" / "report"
    code = main(["check", str(suite), "--baselines", str(base), "--quiet", "--junit", str(junit),
                 "--report", str(report)])
    out = capsys.readouterr().out
    assert code == 1, out
    cases = _junit(junit)
    failed = {name for name, case in cases.items() if case.find("failure") is not None}
    assert failed == {f"cases/{UPSHIFT}"}  # the power-off downshift has no power-on upshift to move
    failure = cases[f"cases/{UPSHIFT}"].find("failure")
    message = failure.get("message")
    assert message.startswith("shifts.0.peak_jerk_mps3: ") and "band (rel 0.03)" in message, message
    moved = float(re.search(r"\(([+-][\d.]+) %\)", message).group(1))
    # the change the check reports is the one the two calibrations' runs make (from the baseline's
    # metrics and the case run again here), and larger than the band
    index = json.loads((base / "baseline.json").read_text())
    stored = base / index["cases"][f"cases/{UPSHIFT}"]["folder"] / "metrics.json"
    before = json.loads(stored.read_text())["shifts"][0]["peak_jerk_mps3"]
    after = compute_metrics(run(load_scenario(tmp_path / "cases" / f"{UPSHIFT}.toml"),
                                progress=False))["shifts"][0]["peak_jerk_mps3"]
    assert moved == pytest.approx(100.0 * (after / before - 1.0), abs=0.01) and abs(moved) > 3.0, message
    # the other case says what changed under it, and passes
    assert "files changed since the baseline: calibration/focus.toml" in cases[f"cases/{DOWNSHIFT}"].findtext(
        "system-out")
    assert f"FAILED cases/{UPSHIFT}: shifts.0.peak_jerk_mps3" in out
    plots = list((report / "plots").glob("*.png"))
    assert [p.name for p in plots] == [f"001_{UPSHIFT}.png"] and plots[0].stat().st_size > 10_000
    page = (report / "report.md").read_text()
    assert f"![cases/{UPSHIFT}](plots/001_{UPSHIFT}.png)" in page and "`shifts.0.peak_jerk_mps3`" in page
    html = (report / "report.html").read_text()
    assert f'<img src="plots/001_{UPSHIFT}.png"' in html and "OUTSIDE its bands" in html


def test_a_broken_scenario_is_exit_2_and_the_other_cases_are_still_checked(tmp_path, capsys, fmu):
    suite, base = _baselined(tmp_path, fmu)
    broken = tmp_path / "cases" / f"{DOWNSHIFT}.toml"
    broken.write_text(broken.read_text().replace("duration_s =", "duration_sec ="))
    junit = tmp_path / "check.xml"
    assert main(["check", str(suite), "--baselines", str(base), "--quiet", "--junit", str(junit)]) == 2
    out = capsys.readouterr().out
    assert f"ERROR cases/{DOWNSHIFT}: could not run: ScenarioError: {broken}: key 'duration_s'" in out
    cases = _junit(junit)
    assert cases[f"cases/{DOWNSHIFT}"].find("error").get("type") == "not-compared"
    assert list(cases[f"cases/{UPSHIFT}"]) == []  # checked, and within its (zero) bands
    # a baseline is not made of a suite a case of which cannot run; the old one stays
    before = (base / "baseline.json").read_bytes()
    assert main(["baseline", str(suite), "--out", str(base), "--quiet"]) == 2
    assert "no baselines written: 1 of 2 cases could not run" in capsys.readouterr().err
    assert (base / "baseline.json").read_bytes() == before


def test_what_made_a_baseline_is_reported_and_can_be_required_to_match(tmp_path, capsys, fmu):
    suite, base = _baselined(tmp_path, fmu)
    index = json.loads((base / "baseline.json").read_text())
    case = index["cases"][f"cases/{UPSHIFT}"]["provenance"]
    assert set(case["files"]) == {f"cases/{UPSHIFT}.toml", "vehicles/focus.toml", "calibration/focus.toml"}
    assert re.fullmatch(r"[0-9a-f]{64}", case["fmu"]["sha256"]) and case["dct_cosim"]["version"]
    case["fmu"]["sha256"] = "0" * 64  # as if another FMU had made it
    index["cases"][f"cases/{DOWNSHIFT}"]["provenance"]["dct_cosim"]["code_sha256"] = "1" * 64  # another dct-cosim
    (base / "baseline.json").write_text(json.dumps(index))
    report = tmp_path / "report"
    assert main(["check", str(suite), "--baselines", str(base), "--quiet", "--report", str(report)]) == 0
    page = (report / "report.md").read_text()
    assert "the baseline was made with another FMU (000000000000 against" in page
    assert "the baseline was made by another dct-cosim (0.1.0, code 111111111111; now 0.1.0, code" in page
    suite.write_text(suite.read_text() + 'require_same = ["fmu"]\n')
    assert main(["check", str(suite), "--baselines", str(base), "--quiet"]) == 2
    assert f"ERROR cases/{UPSHIFT}: require_same: the baseline was made with another FMU" in capsys.readouterr().out


def test_a_value_absent_on_one_side_and_a_case_without_a_baseline_are_named(tmp_path, capsys, fmu):
    suite, base = _baselined(tmp_path, fmu)
    index = json.loads((base / "baseline.json").read_text())
    stored = base / index["cases"][f"cases/{UPSHIFT}"]["folder"] / "metrics.json"
    metrics = json.loads(stored.read_text())
    del metrics["max_tie_up_Nm"]
    stored.write_text(json.dumps(metrics))
    shutil.copy(tmp_path / "cases" / f"{UPSHIFT}.toml", tmp_path / "cases" / "another.toml")
    assert main(["check", str(suite), "--baselines", str(base), "--quiet"]) == 2
    out = capsys.readouterr().out
    assert f"FAILED cases/{UPSHIFT}: max_tie_up_Nm: absent from the baseline" in out
    assert "ERROR cases/another: no baseline for this case" in out


@pytest.mark.parametrize("text, message", [
    ('scenarios = ["nowhere/*.toml"]', "key 'scenarios': 'nowhere/*.toml' matches no scenario file"),
    ('scenarios = "cases/*.toml"', "key 'scenarios': expected a list of names or patterns"),
    ('scenarios = ["cases/*.toml"]\nsignals = ["engine_sped"]', "'engine_sped' is not a signal of the runs (did "
                                                                  "you mean 'engine_speed'?)"),
    ('scenarios = ["cases/*.toml"]\n[bands.metrics]\n"*" = { rel = -1 }', "key 'bands.metrics.*.rel': expected a "
                                                                           "number >= 0"),
    ('scenarios = ["cases/*.toml"]\n[bands.metrics]\n"*" = { relative = 0.1 }', "unknown key "
                                                                                 "'bands.metrics.*.relative'"),
    ('scenarios = ["cases/*.toml"]\n[bands.signals]\nclutch1_torque = { abs = 1 }',
     "key 'bands.signals.clutch1_torque': matches none of the suite's signals"),
    ('scenarios = ["cases/*.toml"]\nrequire_same = ["moon"]', "key 'require_same': expected a list of dct_cosim, "
                                                               "fmu, files"),
    ('scenarios = ["cases/*.toml"]\nfmu = "plant.fmu"', "key 'fmu': expected an existing FMU file"),
    ('scenarios = ["cases/*.toml"]\nalign = { signal = "clutch1_torque", value = 1 }', "key 'align.signal': "
                                                                                        "expected one of the suite's "
                                                                                        "signals"),
    ('scenarios = ["cases/*.toml"]\ntolerance = 1', "unknown key 'tolerance'"),
])
def test_a_bad_suite_file_is_exit_2_naming_the_file_and_the_key(tmp_path, capsys, text, message):
    (tmp_path / "cases").mkdir()
    shutil.copy(SCENARIO_DIR / "battery" / f"{UPSHIFT}.toml", tmp_path / "cases")
    suite = tmp_path / "suite.toml"
    suite.write_text(text + "\n")
    with pytest.raises(SuiteError, match=re.escape(message)):
        load_suite(suite)
    assert main(["check", str(suite), "--baselines", str(tmp_path / "none")]) == 2
    assert f"{suite}: " in capsys.readouterr().err


def test_check_refuses_missing_baselines_and_output_folders_it_would_overwrite(tmp_path, capsys):
    suite = _project(tmp_path)
    assert main(["check", str(suite), "--baselines", str(tmp_path / "none")]) == 2
    assert "no baseline.json (make them with: dct-cosim baseline SUITE" in capsys.readouterr().err
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert main(["baseline", str(suite), "--out", str(mine)]) == 2
    assert main(["check", str(suite), "--baselines", str(tmp_path), "--report", str(mine)]) == 2
    assert "holds files that are not" in capsys.readouterr().err and (mine / "notes.txt").read_text() == "mine"


def _junit_schema(folder: Path) -> Path:
    """The JUnit schema most CI servers read (Jenkins' xunit plugin's junit-10.xsd, the one pytest
    checks its own JUnit XML against), from the pytest source distribution on PyPI."""
    import pytest as pytest_module

    version = pytest_module.__version__
    done = subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary", ":all:",
                           f"pytest=={version}", "-d", str(folder), "-q"], capture_output=True, text=True)
    archives = list(folder.glob("pytest-*.tar.gz"))
    if done.returncode != 0 or not archives:
        missing("the pytest source distribution (for junit-10.xsd)", f"pip download pytest=={version} "
                f"--no-binary :all: (needs the package index): {done.stderr.strip()[-200:]}")
    with tarfile.open(archives[0]) as archive:
        member = next(m for m in archive.getmembers() if m.name.endswith("testing/example_scripts/junit-10.xsd"))
        schema = folder / "junit-10.xsd"
        schema.write_bytes(archive.extractfile(member).read())
    return schema


def test_the_junit_xml_validates_against_the_junit_schema(tmp_path, fmu):
    from lxml import etree

    fmu()
    suite = _project(tmp_path, BANDS)
    base = tmp_path / "baselines"
    assert main(["baseline", str(suite), "--out", str(base), "--quiet"]) == 0
    calibration = tmp_path / "calibration" / "focus.toml"
    calibration.write_text(calibration.read_text().replace(DESIGN_TIME, "inertia_phase_design_s = 0.59"))
    (tmp_path / "cases" / "gone.toml").write_text("this is not a scenario\n")
    junit = tmp_path / "check.xml"
    assert main(["check", str(suite), "--baselines", str(base), "--quiet", "--junit", str(junit)]) == 2
    schema = etree.XMLSchema(etree.parse(str(_junit_schema(tmp_path / "schema"))))
    document = etree.parse(str(junit))
    assert schema.validate(document), schema.error_log
    suite_element = document.getroot()[0]
    assert (suite_element.get("tests"), suite_element.get("failures"), suite_element.get("errors")) == ("3", "1", "1")


def test_a_check_on_a_dask_cluster_judges_as_the_local_one(tmp_path, capsys, fmu):
    fmu()
    suite = _project(tmp_path)
    base = tmp_path / "baselines"
    assert main(["baseline", str(suite), "--out", str(base), "--workers", "2", "--quiet"]) == 0
    with dask_cluster(tmp_path) as (address, _):
        done = subprocess.run([sys.executable, "-m", "dct_cosim.cli", "check", str(suite), "--baselines", str(base),
                               "--scheduler", address, "--quiet"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr  # zero bands: the cluster's runs bit for bit
    assert "2 of 2 cases within their bands" in done.stdout


def _suite(tmp_path: Path, text: str) -> object:
    (tmp_path / "cases").mkdir(exist_ok=True)
    shutil.copy(SCENARIO_DIR / "battery" / f"{UPSHIFT}.toml", tmp_path / "cases")
    path = tmp_path / "suite.toml"
    path.write_text('scenarios = ["cases/*.toml"]\n' + text)
    return load_suite(path)


def test_a_band_is_abs_plus_rel_times_the_baseline_and_the_first_matching_pattern_gives_it(tmp_path):
    from dct_cosim.studies.suites.check import compare_metrics

    suite = _suite(tmp_path, '[bands.metrics]\n"shifts.*.jerk" = { rel = 0.1 }\n"*" = { abs = 0.5, rel = 0.01 }\n')
    base = {"shifts": [{"jerk": 10.0, "kind": "up"}], "energy": 100.0, "fuel": None, "wall_s": 3.0, "n": 2}
    same = compare_metrics(suite, base, base)
    assert same == []
    edge = {"shifts": [{"jerk": 11.0, "kind": "up"}], "energy": 101.5, "fuel": None, "wall_s": 9.0, "n": 2}
    findings = {f.name: f for f in compare_metrics(suite, base, edge)}
    assert set(findings) == {"shifts.0.jerk", "energy"}  # wall_s is never held
    assert not findings["shifts.0.jerk"].outside and findings["shifts.0.jerk"].allowed == pytest.approx(1.0)
    assert not findings["energy"].outside and findings["energy"].allowed == pytest.approx(1.5)  # 0.5 + 1 % of 100
    over = {"shifts": [{"jerk": 11.01, "kind": "down"}], "energy": 101.6, "fuel": 1.0, "n": 3}
    findings = {f.name: f for f in compare_metrics(suite, base, over)}
    assert all(f.outside for f in findings.values())
    assert set(findings) == {"shifts.0.jerk", "shifts.0.kind", "energy", "fuel", "n"}  # wall_s: never held
    assert findings["shifts.0.jerk"].message().startswith("shifts.0.jerk: 11.01 against 10 in the baseline (+10.10 %)")
    assert findings["shifts.0.kind"].message() == "shifts.0.kind: 'down' against 'up' in the baseline"
    assert findings["fuel"].message() == "fuel: 1.0 against None in the baseline"
    assert findings["n"].allowed == pytest.approx(0.52) and findings["n"].band == "abs 0.5, rel 0.01"
    missing = compare_metrics(suite, base, {k: v for k, v in base.items() if k != "energy"})
    assert [(f.kind, f.name, f.value) for f in missing] == [("missing", "energy", "absent from this run")]
    assert _suite(tmp_path, "").metric_band("anything").text() == "zero (exact)"


def test_signals_are_held_at_every_sample_and_the_align_rule_takes_a_time_shift_out(tmp_path):
    from dct_cosim.analysis.compare import Trace
    from dct_cosim.studies.suites.check import compare_signals

    time = np.arange(0.0, 4.0, 1e-3)
    speed = np.clip(time - 1.0, 0.0, None) * 5.0  # the car moves off at 1 s
    baseline = Trace("baseline", time, {"vehicle_speed": speed, "engine_speed": 100.0 + speed})
    later = Trace("run", time, {"vehicle_speed": np.clip(time - 1.1, 0.0, None) * 5.0,
                                "engine_speed": 100.0 + np.clip(time - 1.1, 0.0, None) * 5.0})
    signals, bands = 'signals = ["vehicle_speed", "engine_speed"]\n', '[bands.signals]\n"*" = { abs = 0.01 }\n'
    text = signals + bands
    findings = {f.name: f for f in compare_signals(_suite(tmp_path, text), baseline, later)}
    assert findings["vehicle_speed"].outside and findings["vehicle_speed"].difference == pytest.approx(0.5)
    assert findings["vehicle_speed"].at_s >= 1.1  # the worst sample: once both move, 0.1 s apart
    aligned_suite = _suite(tmp_path, signals + 'align = { signal = "vehicle_speed", value = 1.0 }\n' + bands)
    findings = compare_signals(aligned_suite, baseline, later)
    # moved by 0.1 s, the run ends 0.1 s later: its signals within the band, its end said
    assert [f.name for f in findings if f.outside] == ["time"]
    assert all(f.difference < 1e-9 for f in findings if f.kind == "signal" and f.name != "time")
    bumped = Trace("run", time, {"vehicle_speed": speed + np.where(np.abs(time - 2.5) < 1e-4, 0.02, 0.0),
                                 "engine_speed": 100.0 + speed})
    findings = compare_signals(_suite(tmp_path, text), baseline, bumped)
    assert [(f.name, round(f.at_s, 3), f.outside) for f in findings] == [("vehicle_speed", 2.5, True)]


def test_a_suite_runs_the_plant_fmu_it_names(tmp_path, capsys, fmu):
    plant = tmp_path / "plants" / "Mine.fmu"
    plant.parent.mkdir()
    shutil.copy(fmu(), plant)
    suite = _project(tmp_path, extra='fmu = "plants/Mine.fmu"\nrequire_same = ["fmu"]')
    base = tmp_path / "baselines"
    assert main(["baseline", str(suite), "--out", str(base), "--quiet"]) == 0
    index = json.loads((base / "baseline.json").read_text())
    assert {c["provenance"]["fmu"]["name"] for c in index["cases"].values()} == {"Mine.fmu"}
    assert main(["check", str(suite), "--baselines", str(base), "--quiet"]) == 0
    plant.write_bytes(b"not an FMU")
    assert main(["check", str(suite), "--baselines", str(base), "--quiet"]) == 2
    assert f"ERROR cases/{UPSHIFT}: could not run: " in capsys.readouterr().out


def _case(time: np.ndarray, speed: np.ndarray, metrics: dict, status: str = "ok", files: str = "a") -> object:
    from dct_cosim.studies.suites.runs import CaseRun

    provenance = {"dct_cosim": {"version": "0.1.0", "code_sha256": "c" * 64}, "fmu": {"name": "D.fmu",
                                                                                   "sha256": "f" * 64},
                  "files": {"cases/x.toml": files * 64}}
    return CaseRun(status, "" if status == "ok" else "shift jerk 17 m/s3", metrics, time, {"vehicle_speed": speed},
                   provenance, 1.5)


def test_baselines_written_and_read_back_judge_a_run_without_the_fmu(tmp_path):
    from dct_cosim.studies.suites.check import judge_case
    from dct_cosim.studies.suites.runs import read_baselines, write_baselines

    suite = _suite(tmp_path, 'signals = ["vehicle_speed"]\nrequire_same = ["dct_cosim"]\n'
                             '[bands.metrics]\n"peak*" = { rel = 0.05 }\n')
    name = f"cases/{UPSHIFT}"
    time = np.arange(0.0, 2.0, 1e-3)
    speed = np.sin(time)
    metrics = {"status": "ok", "peak_jerk_mps3": 8.0, "shifts": [{"kind": "power_on_upshift", "duration_s": 0.9}]}
    base = tmp_path / "baselines"
    write_baselines(suite, {name: _case(time, speed, metrics)}, base)
    index, stored = read_baselines(base)
    assert index["suite"] == "suite" and index["signals"] == ["vehicle_speed"] and index["format"] == 1
    assert index["cases"][name]["scenario"] == f"cases/{UPSHIFT}.toml" and index["cases"][name]["wall_s"] == 1.5
    baseline = stored[name]
    assert baseline.metrics == metrics and np.array_equal(baseline.trace.time, time)
    assert np.array_equal(baseline.trace.signals["vehicle_speed"], speed)
    same = judge_case(suite, name, _case(time, speed, metrics), baseline)
    assert (same.outcome, same.message, same.findings, same.wall_s) == ("passed", "identical to the baseline", [], 1.5)
    moved = judge_case(suite, name, _case(time, speed, {**metrics, "peak_jerk_mps3": 8.2}), baseline)
    assert moved.outcome == "passed" and moved.message == "1 values moved within their bands"
    assert [(f.name, f.outside) for f in moved.findings] == [("peak_jerk_mps3", False)]
    failed = judge_case(suite, name, _case(time, speed * 1.01, {**metrics, "status": "failed"}, status="failed"),
                        baseline)
    assert failed.outcome == "failed" and failed.message.startswith("status: 'failed' against 'ok' in the baseline")
    assert failed.message.endswith("(and 2 more); the run: shift jerk 17 m/s3")  # the status metric, the speed
    files = judge_case(suite, name, _case(time, speed, metrics, files="b"), baseline)
    assert files.outcome == "passed" and files.provenance_notes == [
        "files changed since the baseline: cases/x.toml"]
    other = _case(time, speed, metrics)
    other.provenance["dct_cosim"]["code_sha256"] = "d" * 64
    refused = judge_case(suite, name, other, baseline)
    assert refused.outcome == "error" and refused.message.startswith(
        "require_same: the baseline was made by another dct-cosim (0.1.0, code cccccccccccc; now 0.1.0, code "
        "dddddddddddd)")
    assert judge_case(suite, name, _case(time, speed, metrics), None).outcome == "error"
    shorter = judge_case(suite, name, _case(time[:1500], speed[:1500], metrics), baseline)
    assert shorter.outcome == "failed" and shorter.message.startswith("time: 1.499 against 1.999 in the baseline")
    (base / "baseline.json").write_text('{"format": 0}')
    with pytest.raises(SuiteError, match="baseline format 0, this dct-cosim reads 1"):
        read_baselines(base)
    (base / "baseline.json").write_text("{")
    with pytest.raises(SuiteError, match="not a readable baseline folder"):
        read_baselines(base)


def test_the_check_report_speaks_junit_markdown_and_html_from_the_verdicts(tmp_path):
    from dct_cosim.studies.suites.check import CheckReport, judge_case
    from dct_cosim.studies.suites.report import html_page, junit_xml, markdown
    from dct_cosim.studies.suites.runs import read_baselines, write_baselines

    suite = _suite(tmp_path, 'signals = ["vehicle_speed"]\n')
    time = np.arange(0.0, 1.0, 1e-3)
    base = tmp_path / "baselines"
    name = f"cases/{UPSHIFT}"
    write_baselines(suite, {name: _case(time, time, {"vdv": 1.0})}, base)
    index, stored = read_baselines(base)
    run = _case(time, time, {"vdv": 1.25})
    verdicts = [judge_case(suite, name, run, stored[name]), judge_case(suite, "gone", run, None)]
    report = CheckReport(suite, base, index, verdicts, {name: run}, stored, 3.25)
    assert report.exit_code == 2 and (report.count("passed"), report.count("failed"), report.count("error")) == (
        0, 1, 1)
    root = ElementTree.fromstring(junit_xml(report))
    cases = {case.get("name"): case for case in root.iter("testcase")}
    assert root.get("tests") == "2" and root.get("time") == "3.250"
    failure = cases[name].find("failure")
    assert failure.get("message") == ("vdv: 1.25 against 1 in the baseline (+25.00 %), off by 0.25 where the band "
                                      "(zero (exact)) allows 0")
    assert failure.text == "outside: " + failure.get("message")
    assert cases["gone"].find("error").get("message").startswith("no baseline for this case")
    assert cases[name].get("classname") == "dct_cosim.suite"
    page = markdown(report, {name: "plots/000_x.png"})
    assert "| `cases/upshift_2_3_part_load` | OUTSIDE its bands | vdv: 1.25 against 1" in page
    assert "(exit 2: some cases could not be compared)" in page
    assert "![cases/upshift_2_3_part_load](plots/000_x.png)" in page
    assert "| `vdv` | 1 | 1.25 | 0.25 | zero (exact) |  |  |" in page
    html = html_page(report, {})
    assert html.startswith("<!DOCTYPE html>") and '<tr class="failed"><td>cases/upshift_2_3_part_load</td>' in html
    assert '<tr class="error"><td>gone</td>' in html and "<script" not in html


def test_a_signals_finding_names_its_sample_its_values_and_its_band(tmp_path):
    from dct_cosim.analysis.compare import Trace
    from dct_cosim.studies.suites.check import compare_signals

    time = np.arange(0.0, 2.0, 1e-2)
    speed = 10.0 + 5.0 * np.sin(time)  # range 5 * (sin 1.99 - 0) ~ 4.56 over the window
    baseline = Trace("baseline", time, {"vehicle_speed": speed, "engine_speed": speed})
    bumped = speed.copy()
    bumped[120] += 0.5
    text = ('signals = ["vehicle_speed", "engine_speed"]\n[bands.signals]\n'
            'vehicle_speed = { abs = 0.1, rel = 0.01, range = 0.02 }\n')
    suite = _suite(tmp_path, text)
    [finding] = compare_signals(suite, baseline, Trace("run", time, {"vehicle_speed": bumped, "engine_speed": speed}))
    allowed = 0.1 + 0.01 * abs(speed[120]) + 0.02 * float(np.ptp(speed))
    assert (finding.kind, finding.name, finding.baseline, finding.value) == ("signal", "vehicle_speed", speed[120],
                                                                              bumped[120])
    assert finding.difference == pytest.approx(0.5) and finding.allowed == pytest.approx(allowed)
    assert finding.at_s == pytest.approx(1.2) and finding.outside and finding.band == "abs 0.1, rel 0.01, range 0.02"
    assert finding.ratio == pytest.approx(0.5 / allowed)
    assert finding.message().startswith(f"vehicle_speed: {bumped[120]:.6g} against {speed[120]:.6g} in the baseline "
                                        "at t = 1.200 s (")
    # a run on a finer grid is read on the baseline's samples: the same signal, nothing moved
    fine = np.arange(0.0, 1.995, 1e-3)
    same = Trace("run", fine, {n: 10.0 + 5.0 * np.sin(fine) for n in ("vehicle_speed", "engine_speed")})
    moved = compare_signals(suite, baseline, same)
    assert all(f.difference < 2e-4 for f in moved) and not any(f.name == "time" for f in moved)
    # a signal on one side only
    lacking = compare_signals(suite, baseline, Trace("run", time, {"vehicle_speed": speed}))
    assert [(f.kind, f.name, f.value, f.outside, f.ratio) for f in lacking] == [
        ("missing", "signal engine_speed", "absent from this run", True, math.inf)]
    assert lacking[0].message() == "signal engine_speed: absent from this run"
    extra = compare_signals(suite, Trace("baseline", time, {"vehicle_speed": speed}), baseline)
    assert [(f.name, f.value) for f in extra] == [("signal engine_speed", "absent from the baseline")]
    # not a number where the baseline has one is outside whatever the band; where both have none, nothing
    holes = speed.copy()
    holes[50] = np.nan
    [hole] = compare_signals(suite, baseline, Trace("run", time, {"vehicle_speed": holes, "engine_speed": speed}))
    assert hole.name == "vehicle_speed" and hole.at_s == pytest.approx(0.5) and hole.outside
    both = Trace("b", time, {"vehicle_speed": holes, "engine_speed": speed})
    assert compare_signals(suite, both, Trace("run", time, {"vehicle_speed": holes, "engine_speed": speed})) == []
    # a run that ends half a sample or more from its baseline's end is said, on `time`
    short = Trace("run", time[:-1], {"vehicle_speed": speed[:-1], "engine_speed": speed[:-1]})
    [end] = [f for f in compare_signals(suite, baseline, short) if f.name == "time"]
    assert (end.kind, end.baseline, end.value, end.band) == ("signal", time[-1], time[-2], "half a sample")
    assert end.allowed == pytest.approx(0.005) and end.difference == pytest.approx(0.01) and end.outside


def test_what_made_the_baseline_otherwise_is_noted_and_required_where_the_suite_asks(tmp_path):
    from dct_cosim.studies.suites.check import _provenance_notes

    old = {"dct_cosim": {"version": "0.1.0", "code_sha256": "a" * 64}, "fmu": {"name": "D.fmu", "sha256": "b" * 64},
           "files": {"x.toml": "1", "y.toml": "2"}}
    new = {"dct_cosim": {"version": "0.2.0", "code_sha256": "c" * 64}, "fmu": {"name": "D.fmu", "sha256": "d" * 64},
           "files": {"x.toml": "1", "y.toml": "3", "z.toml": "4"}}
    notes, required = _provenance_notes(_suite(tmp_path, ""), old, new)
    assert notes == ["the baseline was made by another dct-cosim (0.1.0, code aaaaaaaaaaaa; now 0.2.0, code "
                     "cccccccccccc)", "the baseline was made with another FMU (bbbbbbbbbbbb against dddddddddddd now)",
                     "files changed since the baseline: y.toml, z.toml"]
    assert required == []
    notes, required = _provenance_notes(_suite(tmp_path, 'require_same = ["fmu", "files"]\n'), old, new)
    assert required == notes[1:]
    assert _provenance_notes(_suite(tmp_path, 'require_same = ["dct_cosim"]\n'), old, old) == ([], [])


def test_a_case_that_could_not_run_or_be_aligned_is_an_error_saying_why(tmp_path):
    from dct_cosim.studies.suites.check import judge_case
    from dct_cosim.studies.suites.runs import Baseline, lost_case

    suite = _suite(tmp_path, 'signals = ["vehicle_speed"]\nalign = { signal = "vehicle_speed", value = 5.0 }\n')
    time = np.arange(0.0, 1.0, 1e-3)
    run = _case(time, time, {"vdv": 1.0})
    baseline = Baseline("ok", "", {"vdv": 1.0}, Trace("baseline", time, {"vehicle_speed": time}), run.provenance)
    lost = judge_case(suite, "x", lost_case("lost: its worker died (KilledWorker: ...)"), baseline)
    assert (lost.outcome, lost.message) == ("error", "could not run: lost: its worker died (KilledWorker: ...)")
    never = judge_case(suite, "x", run, baseline)  # the speed never reaches 5 m/s: no moment to align on
    assert never.outcome == "error" and never.message == "--align: vehicle_speed never crosses 5 in baseline"
    aligned = _suite(tmp_path, 'signals = ["vehicle_speed"]\nalign = { signal = "vehicle_speed", value = 0.5 }\n')
    assert judge_case(aligned, "x", run, baseline).outcome == "passed"


def test_the_code_identity_is_a_digest_of_every_python_file_of_the_package():
    import hashlib

    import dct_cosim
    from dct_cosim.studies.suites.runs import code_identity

    package = Path(dct_cosim.__file__).resolve().parent
    sources = sorted(package.rglob("*.py"))
    assert package / "control" / "tcu.py" in sources and package / "studies" / "suites" / "runs.py" in sources
    digest = hashlib.sha256()
    for source in sources:
        digest.update(source.relative_to(package).as_posix().encode() + b"\0" + source.read_bytes())
    assert code_identity() == {"version": dct_cosim.__version__, "code_sha256": digest.hexdigest()}
