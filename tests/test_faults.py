"""Faults a careless or unlucky user meets: each gives one clear message or a run, never a
traceback, a lost result, an overwritten input or a silent wrong answer."""

from __future__ import annotations

import json
import os
import re
import signal
import socketserver
import subprocess
import sys
import threading
import time
from collections import Counter
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from conftest import free_port
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dct_cosim.analysis.compare import CompareError, compare, load_bands, load_trace
from dct_cosim.analysis.results import is_result_folder
from dct_cosim.cli import main
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import ScenarioError, load_scenario
from dct_cosim.plants.plant import PlantError
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.studies import executors as executors_module
from dct_cosim.studies.calibrate import CalibrationFailed, calibrate, load_problem
from dct_cosim.studies.executors import SweepError
from dct_cosim.studies.sweep import load_sweep, read_table, run_sweep

VEHICLE = SCENARIO_DIR / "vehicles" / "focus.toml"
CALIBRATION = SCENARIO_DIR / "calibration" / "focus.toml"
SHORT = SCENARIO_DIR / "upshift_1_2_short.toml"


def _scenario(tmp_path: Path, text: str | None = None, vehicle: str | None = None, name="s.toml") -> Path:
    """A copy of the short upshift in tmp_path, with absolute paths, optionally edited."""
    base = SHORT.read_text().replace('"vehicles/focus.toml"', f'"{vehicle or VEHICLE}"').replace(
        '"calibration/focus.toml"', f'"{CALIBRATION}"')
    path = tmp_path / name
    path.write_text(text(base) if callable(text) else (text or base))
    return path


def _vehicle(tmp_path: Path, old: str, new: str) -> Path:
    path = tmp_path / "vehicle.toml"
    text = VEHICLE.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


# -- run --------------------------------------------------------------------------------------

def test_an_fmu_start_error_names_the_parameter_and_replaces_the_old_results(tmp_path, capsys, fmu):
    fmu()
    out = tmp_path / "out"
    assert main(["run", str(_scenario(tmp_path)), "--out", str(out), "--quiet"]) == 0
    assert (out / "overview.png").exists()
    bad = _scenario(tmp_path, vehicle=_vehicle(tmp_path, '"vehicle.m" = 1400.0', '"vehicle.m" = -1400.0'),
                    name="bad.toml")
    assert main(["run", str(bad), "--out", str(out), "--quiet", "--no-plots"]) == 1
    error = capsys.readouterr().err
    assert "vehicle.m" in error and "-1400" in error and "outside" in error
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed" and "vehicle.m" in metrics["error"]
    assert not (out / "overview.png").exists()  # the folder is the new run's, whole: no file of the old one
    assert not list(tmp_path.glob(".out.tmp-*"))


def test_a_misspelled_fmu_parameter_is_named(tmp_path, capsys, fmu):
    fmu()
    bad = _scenario(tmp_path, vehicle=_vehicle(tmp_path, '"vehicle.c_d" = 0.328', '"vehicle.cd" = 0.328'))
    assert main(["run", str(bad), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 1
    assert "'vehicle.cd' is not a tunable parameter" in capsys.readouterr().err


def test_a_plant_whose_start_failed_starts_again(fmu):
    scenario = load_scenario(SHORT)
    with make_plant(fmu()) as plant:
        with pytest.raises(PlantError, match="vehicle.m"):
            plant.start({**scenario.parameters, "vehicle.m": -1.0})
        plant.start(scenario.parameters)  # reset from the error state, not "not allowed in state"


def test_two_plants_keep_their_own_messages(fmu):
    scenario = load_scenario(SHORT)
    with make_plant(fmu()) as first, make_plant(fmu()) as second:
        with pytest.raises(PlantError, match="Ie"):
            first.start({**scenario.parameters, "Ie": -1.0})
        second.start(scenario.parameters)
        assert any("'Ie'" in m for m in first.messages)
        assert not any("'Ie'" in m for m in second.messages)


def test_out_that_is_a_file_fails_before_the_run(tmp_path, capsys, fmu):
    fmu()
    target = tmp_path / "taken"
    target.write_text("not a folder")
    start = time.perf_counter()
    assert main(["run", str(_scenario(tmp_path)), "--out", str(target), "--quiet"]) == 2
    assert time.perf_counter() - start < 5.0
    assert "is not a folder" in capsys.readouterr().err and target.read_text() == "not a folder"


def test_a_folder_with_other_files_is_never_replaced_by_results(tmp_path, capsys, fmu):
    fmu()
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    assert main(["run", str(_scenario(tmp_path)), "--out", str(tmp_path), "--quiet"]) == 2
    assert "holds files that are not a run's results" in capsys.readouterr().err and notes.read_text() == "mine"


def _signals_as_in_a_shell() -> None:
    """The child starts with the signals a shell gives a command: none blocked or ignored,
    whatever libraries loaded by earlier tests did to this process's mask (a signal blocked
    here stays blocked across exec, and the run then finishes without seeing it)."""
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)


def test_a_signal_at_any_moment_stops_the_run_between_two_steps(tmp_path, monkeypatch, fmu):
    """SIGINT and SIGTERM at random moments of a run (kept samples in blocks of 8, spilled past 40,
    so that many an interrupt falls on a hand-over): each run stops between two steps, says so, and
    keeps rows that are, to the bit, the first rows of the run left alone. The moment is set by the
    run's own progress, not by the clock: in half the trials a timer started at a random step sends
    the signal after a random fraction of a millisecond (landing wherever the loop then is), and the
    run waits for it fifty steps later if it has not come yet (a loaded machine); in the other half
    the signal comes inside a random hand-over of a block of kept samples, the moment an interrupt
    once lost a block. Every trial is interrupted."""
    import numpy as np

    from dct_cosim.cosim import recording
    from dct_cosim.cosim.master import make_plant, raise_interrupted, run
    from dct_cosim.inputs.scenario import load_scenario

    monkeypatch.setattr(recording, "BLOCK_ROWS", 8)
    monkeypatch.setattr(recording, "IN_MEMORY_ROWS", 40)
    # as the CLI has them (and Python in a shell: a test run in the background starts with SIGINT ignored)
    before = signal.signal(signal.SIGTERM, raise_interrupted)
    before_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        scenario = load_scenario(_scenario(tmp_path))
        steps = round(scenario.duration_s / scenario.step_s)
        with make_plant(fmu()) as plant:
            whole = run(scenario, plant=plant, progress=False)
            assert whole.status == "ok", whole.error
            rng = np.random.default_rng()
            stopped = 0
            for trial in range(12):
                signum = (signal.SIGINT, signal.SIGTERM)[trial % 2]
                at, delay = int(rng.integers(steps // 10, steps // 2)), float(rng.uniform(0.0, 1e-3))
                sent = threading.Event()

                def send(signum=signum, sent=sent):
                    os.kill(os.getpid(), signum)
                    sent.set()

                if trial % 4 >= 2:  # inside the hand-over of a block of kept samples
                    handed, keep_block = [0, int(rng.integers(3, 30))], recording.Samples._keep_block

                    def in_hand_over(samples, handed=handed, keep_block=keep_block, send=send):
                        handed[0] += 1
                        if handed[0] == handed[1]:
                            send()
                        keep_block(samples)

                    monkeypatch.setattr(recording.Samples, "_keep_block", in_hand_over)
                    result = run(scenario, plant=plant, progress=False)
                    monkeypatch.setattr(recording.Samples, "_keep_block", keep_block)
                    assert sent.is_set()
                    _same_start_of(result, whole, signum)
                    stopped += result.status == "interrupted"
                    continue
                calls = [0]
                step = type(plant).step

                def stepped(row, dt, calls=calls, at=at, delay=delay, sent=sent, send=send, step=step):
                    calls[0] += 1
                    if calls[0] == at:
                        threading.Timer(delay, send).start()
                    elif calls[0] == at + 50:
                        assert sent.wait(30.0)
                    return step(plant, row, dt)

                monkeypatch.setattr(plant, "step", stepped, raising=False)
                result = run(scenario, plant=plant, progress=False)
                monkeypatch.delattr(plant, "step")
                assert sent.is_set()
                _same_start_of(result, whole, signum)
                stopped += result.status == "interrupted"
    finally:
        restored = signal.signal(signal.SIGTERM, before)
        restored_int = signal.signal(signal.SIGINT, before_int)
    # the handlers the runs found are back
    assert restored_int is signal.default_int_handler and restored is raise_interrupted
    assert stopped == 12


def _same_start_of(result, whole, signum) -> None:
    """An interrupted run's rows are the first rows of the whole run, to the bit; it says why."""
    import numpy as np

    rows = len(result.time)
    assert len(result.outputs) == rows == len(result.inputs)
    assert np.array_equal(result.outputs, whole.outputs[:rows])
    assert np.array_equal(result.inputs[:-1], whole.inputs[:rows - 1])
    if result.status == "interrupted":
        name = "SIGINT (Ctrl-C)" if signum == signal.SIGINT else "SIGTERM"
        assert result.error.startswith(f"interrupted by {name} at t=") and 1 < rows < len(whole.time)
    else:  # the signal came after the last step: the run was whole
        assert result.status == "ok" and rows == len(whole.time)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_keeps_what_it_computed(tmp_path, signum, code, fmu):
    fmu()
    long = _scenario(tmp_path, lambda text: text.replace("duration_s = 2.0", "duration_s = 600.0"))
    assert "duration_s = 600.0" in long.read_text()
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "dct_cosim.cli", "run", str(long), "--out", str(out), "--quiet",
                                "--no-plots"], stderr=subprocess.PIPE, text=True, preexec_fn=_signals_as_in_a_shell)
    time.sleep(4.0)
    process.send_signal(signum)
    _, error = process.communicate(timeout=60)
    assert process.returncode == code, error
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and 0 < metrics["simulated_s"] < 600.0
    assert "interrupted" in error


# -- values that are numbers but nonsense -------------------------------------------------------

def test_nonsense_numbers_are_refused(tmp_path):
    calibration = tmp_path / "calibration.toml"
    lines = CALIBRATION.read_text().splitlines()
    gain = lines.index(next(line for line in lines if line.startswith("[launch.pid]"))) + 1
    assert lines[gain].startswith("kp = ")
    lines[gain] = "kp = -0.1"
    calibration.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError, match="'launch.pid.kp': expected number >= 0"):
        load_scenario(_scenario(tmp_path, lambda t: t.replace(str(CALIBRATION), str(calibration))))
    with pytest.raises(ScenarioError, match="a shift at the end never happens"):
        load_scenario(_scenario(tmp_path, lambda t: t.replace("time_s = 0.5", "time_s = 2.0")))
    with pytest.raises(ScenarioError, match="at most the duration"):
        load_scenario(_scenario(tmp_path, lambda t: t.replace("duration_s = 2.0", "duration_s = 0.01\nstep_s = 0.05")))


def test_a_schedule_without_hysteresis_is_refused(tmp_path):
    calibration = tmp_path / "calibration.toml"
    text = CALIBRATION.read_text()
    # the 2-1 downshift above the 1-2 upshift: the schedule would shift 1-2-1-2 at one speed
    old = "2 = [12.9, 15.3, 18.4, 27.0, 43.0]"
    assert old in text
    calibration.write_text(text.replace(old, "2 = [12.9, 17.0, 18.4, 27.0, 43.0]"))
    with pytest.raises(ScenarioError, match=r"'schedule.downshift_kmh.2': expected speeds below upshift_kmh.1.*hunts"):
        load_scenario(_scenario(tmp_path, lambda t: t.replace(str(CALIBRATION), str(calibration))))


# -- messages that name the file ------------------------------------------------------------------

def test_file_faults_name_the_file(tmp_path):
    bom = _scenario(tmp_path, name="bom.toml")
    bom.write_bytes(b"\xef\xbb\xbf" + bom.read_bytes())
    load_scenario(bom)  # a byte-order mark is fine
    latin = _scenario(tmp_path, name="latin.toml")
    latin.write_bytes(latin.read_bytes().replace(b"Launch", b"L\xe4unch", 1) if b"Launch" in latin.read_bytes()
                      else b"# caf\xe9\n" + latin.read_bytes())
    with pytest.raises(ScenarioError, match=r"latin.toml: line \d+: not UTF-8"):
        load_scenario(latin)
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    with pytest.raises(ScenarioError, match="folder.toml: is a folder"):
        load_scenario(folder)
    with pytest.raises(SweepError, match="folder.toml: is a folder"):
        load_sweep(folder)


@pytest.mark.parametrize("workers", ["0", "-3", "two"])
def test_workers_must_be_a_positive_number(workers, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", str(SCENARIO_DIR / "sweeps" / "upshift_ramps.toml"), "--workers", workers])
    assert exit_.value.code == 2 and "worker processes >= 1" in capsys.readouterr().err


def test_run_needs_no_compiler_when_the_fmu_is_up_to_date(tmp_path, monkeypatch, fmu):
    fmu()
    monkeypatch.setenv("CC", "no-such-cc")
    assert main(["run", str(_scenario(tmp_path)), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 0


# -- compare ------------------------------------------------------------------------------------------

def _log(tmp_path: Path, header: str, rows: list[str], name="log.csv") -> Path:
    path = tmp_path / name
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def test_compare_faults(tmp_path):
    first = load_trace(_log(tmp_path, "time,engine_speed", ["0,1", "1,2", "2,3"], "a.csv"))
    second = load_trace(_log(tmp_path, "time,other", ["0,1", "1,2", "2,3"], "b.csv"))
    with pytest.raises(CompareError, match="no signal in common"):
        compare(first, second)
    with pytest.raises(CompareError, match=r"b.csv: line 3: not a number"):
        load_trace(_log(tmp_path, "time,engine_speed", ["0,1", "1,x", "2,3"], "b.csv"))
    tolerance = tmp_path / "tolerance.toml"
    tolerance.write_text("[engine_sped]\nrms = 0.1\n")
    with pytest.raises(CompareError, match="'engine_sped': not a compared signal"):
        load_bands(tolerance)
    tolerance.write_text("[engine_speed]\nrsm = 0.1\n")
    with pytest.raises(CompareError, match="'engine_speed.rsm': unknown band"):
        load_bands(tolerance)
    tolerance.write_text("engine_speed = 0.1\n")
    with pytest.raises(CompareError, match="'engine_speed': expected a table"):
        load_bands(tolerance)
    mapping = tmp_path / "map.toml"
    mapping.write_text("time = \n")
    with pytest.raises(CompareError, match="map.toml: not valid TOML"):
        load_trace(_log(tmp_path, "t,x", ["0,1", "1,2"]), mapping)


CSV_CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-3, 3).map(str),
                      st.sampled_from(["", "x", "1e3", " 2", "nan"]))


def test_random_csv_logs_never_give_a_traceback(tmp_path):
    # logs that mostly load (a time column and compared signals, numeric cells), so that compare()
    # itself is reached by most of them; the share that gets past each stage is held
    reference = load_trace(_log(tmp_path, "time,engine_speed,vehicle_speed", ["0,1,2", "1,2,3", "2,3,1"], "ref.csv"))
    stages: Counter[str] = Counter()

    logger = st.permutations(["engine_speed", "vehicle_speed", "x"]).flatmap(
        lambda names: st.integers(1, 3).map(lambda count: ["time", *names[:count]]))  # a logger's header
    anything = st.lists(st.sampled_from(["time", "engine_speed", "vehicle_speed", "x", "time [s]", ""]), min_size=1,
                        max_size=4)

    @settings(max_examples=400, deadline=None)
    @given(header=st.one_of(logger, logger, logger, anything),  # three in four a logger's
        rows=st.one_of(st.integers(2, 8), st.integers(0, 8)), data=st.data())
    def check(header, rows, data):
        numeric = data.draw(st.integers(0, 3), "numeric") > 0  # three in four logs are numbers only
        cell = st.floats(-1e3, 1e3).map(repr) if numeric else CSV_CELLS
        cells = [[data.draw(cell) for _ in header] for _ in range(rows)]
        if numeric and header[0] == "time":  # times that grow, as a logger writes them
            for number, row in enumerate(cells):
                row[0] = repr(0.1 * number)
        path = tmp_path / "random.csv"
        path.write_text(",".join(header) + "\n" + "\n".join(",".join(row) for row in cells) + "\n")
        try:
            trace = load_trace(path)
        except CompareError:
            stages["refused by load_trace"] += 1
            return
        try:
            report = compare(reference, trace)
        except CompareError:
            stages["refused by compare"] += 1
            return
        stages["compared"] += 1
        assert isinstance(report["passed"], bool)

    check()
    total = sum(stages.values())
    print(f"random CSV logs: {dict(stages)} of {total}")
    # about 45 % compared and 50 % refused on loading, measured over many seeds
    assert stages["compared"] >= 0.2 * total and stages["refused by load_trace"] >= 0.05 * total, stages


TOML_TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=4)  # TOML holds no lone surrogate
TOML_VALUES = st.recursive(st.one_of(st.integers(-5, 5), st.floats(allow_nan=True), TOML_TEXT, st.booleans()),
                           lambda children: st.lists(children, max_size=3) | st.dictionaries(
                               st.sampled_from(["throttle", "brake", "grade", "time_s", "to_gear", "gear", "x",
                                                "extra_mass_kg", "vehicle_speed_kmh"]), children,
                               max_size=3), max_leaves=8)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if value != value else ("inf" if value == float("inf") else "-inf" if value == float("-inf")
                                              else repr(value))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"


# values each key of a scenario takes when it is right, drawn beside the random ones, so that many
# documents get past the first checks and reach the later ones
SCENARIO_VALUES = {
    "name": st.sampled_from(["a", "random_drive"]), "duration_s": st.sampled_from([0.5, 1.0, 2.0]),
    "step_s": st.sampled_from([1e-3, 2e-3]), "mode": st.sampled_from(["launch", "drive"]),
    "schedule": st.booleans(),
    "driver": st.sampled_from([{"throttle": [[0.0, 0.2]]},
                               {"throttle": [[0.0, 0.1], [1.0, 0.3]], "brake": [[0.0, 0.0]]}]),
    "road": st.sampled_from([{"grade": [[0.0, 0.0]]}, {"extra_mass_kg": 100.0}]),
    "start": st.sampled_from([{"gear": 1, "vehicle_speed_kmh": 10.0}, {}]),
    "shift": st.sampled_from([[{"time_s": 0.5, "to_gear": 2}], []]),
}


def _stage(error: ScenarioError) -> str:
    """Where a document was refused: the key its error names."""
    found = re.search(r"key '([^']+)'", str(error))
    return found.group(1).split(".")[0].split("[")[0] if found else "the file"


def test_random_scenario_documents_never_give_a_traceback(tmp_path):
    # random values (TOML that can be read: no lone surrogates) over a valid scenario; a refusal is
    # a ScenarioError, any other exception fails; the share refused at each key, and loaded, is held
    base = {"name": "fuzzed", "vehicle": str(VEHICLE), "calibration": str(CALIBRATION), "duration_s": 1.0,
            "driver": {"throttle": [[0.0, 0.2]]}}
    stages: Counter[str] = Counter()

    @settings(max_examples=400, deadline=None)
    @given(document=st.dictionaries(st.sampled_from([*SCENARIO_VALUES, "plant", "vehicle", "calibration"]),
                                    TOML_VALUES, max_size=3),
           right=st.dictionaries(st.sampled_from(list(SCENARIO_VALUES)), st.just(None), max_size=4), data=st.data())
    def check(document, right, data):
        chosen = {**base, **document, **{key: data.draw(SCENARIO_VALUES[key], key) for key in right}}
        path = tmp_path / "random.toml"
        path.write_text("\n".join(f"{k} = {_toml(v)}" for k, v in chosen.items()) + "\n")
        try:
            load_scenario(path)
        except ScenarioError as error:
            stages[_stage(error)] += 1
            return
        stages["loaded"] += 1

    check()
    total = sum(stages.values())
    print(f"random scenario documents: {dict(stages)} of {total}")
    # about 20 % loaded, 15 % refused at the name, measured over many seeds
    assert stages["loaded"] >= 0.1 * total and stages["name"] <= 0.3 * total, stages
    assert len([stage for stage in stages if stage != "loaded"]) >= 6, stages  # refused at many keys


# -- sweeps -----------------------------------------------------------------------------------------

def _small_sweep(tmp_path: Path, seed: int = 1, runs: int = 3) -> Path:
    path = tmp_path / f"sweep_{seed}.toml"
    path.write_text(f'base = "{SHORT}"\ndesign = "random"\nruns = {runs}\nseed = {seed}\n[parameters]\n'
                    '"calibration.power_on_upshift.inertia_phase_design_s" = { min = 0.5, max = 0.8 }\n')
    return path


class _Banner(socketserver.BaseRequestHandler):
    def handle(self):
        self.request.sendall(b"\xff" * 64 + b"SSH-2.0-not-dask\r\n" * 4)
        time.sleep(0.5)


def _serve(server_class, handler) -> tuple[object, int]:
    server_class.daemon_threads = True  # a handler stuck on a peer that talks Dask does not hold up shutdown
    server = server_class(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, server.server_address[1]


def test_a_scheduler_address_that_is_no_scheduler_fails_fast_and_leaves_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(executors_module, "SCHEDULER_TIMEOUT_S", 2.0)
    sweep = load_sweep(_small_sweep(tmp_path))
    web, web_port = _serve(ThreadingHTTPServer, SimpleHTTPRequestHandler)
    banner, banner_port = _serve(socketserver.ThreadingTCPServer, _Banner)
    try:
        for port in (free_port(), web_port, banner_port):
            out = tmp_path / f"out_{port}"
            start = time.perf_counter()
            with pytest.raises(SweepError, match=f"--scheduler tcp://127.0.0.1:{port}"):
                run_sweep(sweep, out, scheduler=f"tcp://127.0.0.1:{port}", progress=False)
            assert time.perf_counter() - start < 15.0
            assert not (out / "sweep.csv").exists()  # nothing that would block a plain rerun
    finally:
        web.shutdown()
        banner.shutdown()


def test_resume_keeps_good_rows_redoes_the_rest_and_refuses_another_design(tmp_path, fmu):
    fmu()
    sweep = load_sweep(_small_sweep(tmp_path))
    table = run_sweep(sweep, tmp_path / "out", progress=False)
    rows = table.read_text().splitlines()
    header, good = rows[0], rows[1:]
    assert len(good) == 3
    # a short row, a duplicate, a foreign row (values of no run of this design), a failed run
    foreign = good[0].split(",")
    foreign[0] = "1"
    foreign[3] = "0.123456"
    failed = good[2].split(",")
    failed[1] = "failed"
    table.write_text("\n".join([header, good[0], good[0], ",".join(foreign), ",".join(failed), good[1][:20]]) + "\n")
    run_sweep(sweep, tmp_path / "out", resume=True, progress=False)
    final = read_table(table)
    assert sorted(int(r["run"]) for r in final) == [0, 1, 2] and all(r["status"] == "ok" for r in final)
    assert final[0] == read_table(table)[0]
    with pytest.raises(SweepError, match="another sweep design"):
        run_sweep(load_sweep(_small_sweep(tmp_path, seed=2)), tmp_path / "out", resume=True, progress=False)
    with pytest.raises(SweepError, match="exists: use --resume"):
        run_sweep(sweep, tmp_path / "out", progress=False)


def _extracted_fmus(root: Path) -> set[str]:
    return {str(p) for p in root.glob("tmp*") if (p / "modelDescription.xml").is_file()}


def test_a_sweep_cleans_up_its_workers_extracted_fmus(tmp_path, fmu, monkeypatch):
    # in a temporary folder of the sweep's own (the machine's is shared with whatever else runs)
    import tempfile

    fmu()
    private = tmp_path / "tmp"
    private.mkdir()
    monkeypatch.setenv("TMPDIR", str(private))
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    run_sweep(load_sweep(_small_sweep(tmp_path, runs=4)), tmp_path / "out", workers=2, progress=False)
    run_sweep(load_sweep(_small_sweep(tmp_path, seed=3, runs=2)), tmp_path / "serial", progress=False)
    assert _extracted_fmus(private) == set()


def test_workers_die_with_a_killed_sweep(tmp_path, fmu):
    fmu()
    sweep = _small_sweep(tmp_path, runs=200)
    process = subprocess.Popen([sys.executable, "-m", "dct_cosim.cli", "sweep", str(sweep), "--workers", "2",
                                "--out", str(tmp_path / "out")], stderr=subprocess.DEVNULL)
    table = tmp_path / "out" / "sweep.csv"
    deadline = time.time() + 60
    while time.time() < deadline and (not table.exists() or len(table.read_text().splitlines()) < 3):
        time.sleep(0.2)
    children = [int(p) for p in Path(f"/proc/{process.pid}/task/{process.pid}/children").read_text().split()]
    assert children
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(Path(f"/proc/{c}").exists() and "zombie" not in
                                         Path(f"/proc/{c}/status").read_text() for c in children):
        time.sleep(0.2)
    assert not [c for c in children if Path(f"/proc/{c}").exists() and "zombie" not in
                Path(f"/proc/{c}/status").read_text()]


# -- calibrate --------------------------------------------------------------------------------------

def _problem(tmp_path: Path, output: str = "tuned.toml") -> Path:
    path = tmp_path / "problem.toml"
    path.write_text(f'base = "{SHORT}"\noutput = "{output}"\nseed = 1\nmax_generations = 1\npopulation = 2\n'
                    '[parameters]\n"power_on_upshift.inertia_phase_design_s" = { min = 0.5, max = 0.8 }\n'
                    '[objective]\nshift_duration_s = 1.0\n')
    return path


def test_calibrate_writes_only_into_its_folder_and_never_over_inputs_or_results(tmp_path, fmu):
    fmu()
    with pytest.raises(SweepError, match="a file name for the new calibration"):
        load_problem(_problem(tmp_path, "../vehicles/focus.toml"))
    problem = load_problem(_problem(tmp_path, "focus.toml"))
    calibration = CALIBRATION.read_text()
    with pytest.raises(SweepError, match="is an input of the calibration problem"):
        calibrate(problem, CALIBRATION.parent)
    assert CALIBRATION.read_text() == calibration
    problem = load_problem(_problem(tmp_path))
    report = calibrate(problem, tmp_path / "out")
    assert Path(report["calibration_written"]) == (tmp_path / "out" / "tuned.toml").resolve()
    with pytest.raises(SweepError, match="exists"):
        calibrate(problem, tmp_path / "out")
    calibrate(problem, tmp_path / "out", force=True)


def test_a_calibration_where_every_run_fails_writes_nothing(tmp_path, monkeypatch, fmu):
    fmu()

    def failing(base, values, target=None, rating=None):
        return {"status": "failed", "error": "PlantError: engine stalled",
                **{m: float("nan") for m in executors_module.METRICS}}

    monkeypatch.setattr(executors_module, "evaluate", failing)
    problem = load_problem(_problem(tmp_path))
    with pytest.raises(CalibrationFailed, match="engine stalled"):
        calibrate(problem, tmp_path / "out")
    assert not (tmp_path / "out" / "tuned.toml").exists()


def test_parameters_left_out_of_the_vehicle_file_are_listed(tmp_path, capsys, fmu):
    fmu()
    lines = [line for line in VEHICLE.read_text().splitlines() if not line.startswith('"vehicle.c_d"')]
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    assert main(["run", str(_scenario(tmp_path, vehicle=vehicle)), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert "ran at their Modelica defaults" in capsys.readouterr().out
    assert "vehicle.c_d" in json.loads((out / "metrics.json").read_text())["parameters_at_model_defaults"]


# -- a run that did not do what was asked says so ----------------------------------------------------

def test_a_shift_that_never_completes_fails_the_run(tmp_path, fmu):
    fmu()
    weak = tmp_path / "weak.toml"
    # the plant's CL2 actuator gives at most 20 N.m: the 1-2 upshift at 55 N.m of engine torque
    # can never bring the engine down to 2nd
    weak.write_text(SHORT.read_text().replace('"vehicles/', f'"{SHORT.parent}/vehicles/').replace(
        '"calibration/', f'"{SHORT.parent}/calibration/').replace("duration_s = 2.0", "duration_s = 3.0")
                    + '\n[plant]\n"clutch2.tau_capacity_max" = 20.0\n')
    with make_plant(fmu()) as plant:
        result = run(load_scenario(weak), plant=plant, progress=False)
    assert result.status == "failed" and "shift 1-2" in result.error and "has not completed" in result.error


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plant=st.dictionaries(st.sampled_from(["i1", "vehicle.m", "engine.fullLoad.values", "engine.map", "x.y",
                                              "clutch1.friction.values", "vehicle.r_tire"]), TOML_VALUES, max_size=4),
       meta=st.dictionaries(st.sampled_from(["name", "description", "other"]), TOML_VALUES, max_size=2))
def test_random_vehicle_files_never_give_a_traceback(tmp_path, plant, meta):
    lines = VEHICLE.read_text().splitlines()
    start = lines.index("[plant]")
    body = [line for line in lines[start + 1:] if line.split(" = ")[0].strip('"') not in plant]
    text = "[vehicle]\n" + "\n".join(f"{k} = {_toml(v)}" for k, v in {"name": "v", **meta}.items()) + "\n[plant]\n"
    text += "\n".join(body + [f'"{k}" = {_toml(v)}' for k, v in plant.items()]) + "\n"
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(text)
    try:
        load_scenario(_scenario(tmp_path, vehicle=vehicle))
    except ScenarioError:
        pass


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(document=st.dictionaries(st.sampled_from(["base", "design", "parameters", "runs", "seed", "target"]),
                                TOML_VALUES, max_size=5))
def test_random_sweep_files_never_give_a_traceback(tmp_path, document):
    path = tmp_path / "sweep.toml"
    path.write_text("\n".join(f"{k} = {_toml(v)}" for k, v in {"base": str(SHORT), **document}.items()) + "\n")
    try:
        load_sweep(path)
    except SweepError:
        pass


def test_a_run_too_big_for_the_memory_is_refused_before_it_starts_with_the_way_out(tmp_path, capsys):
    # step_s = 1e-5 for an hour: 3.6e8 samples of 50 signals, far beyond any machine's memory
    huge = _scenario(tmp_path, lambda text: text.replace("duration_s = 2.0\n", "duration_s = 3600.0\nstep_s = 1e-5\n"))
    out = tmp_path / "out"
    assert main(["run", str(huge), "--out", str(out), "--quiet", "--no-plots"]) == 2
    message = capsys.readouterr().err
    assert "GiB" in message and "record_step_s" in message and str(huge) in message
    assert not out.exists()


def test_a_start_faster_than_the_start_gear_can_go_is_refused_naming_the_key(tmp_path, capsys):
    impossible = _scenario(tmp_path, lambda text: text.replace("vehicle_speed_kmh = 22.0", "vehicle_speed_kmh = 200.0"))
    assert main(["run", str(impossible), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 2
    message = capsys.readouterr().err
    assert "key 'start.vehicle_speed_kmh'" in message and "rev limit" in message and "found 200" in message


def test_a_second_writer_into_the_same_out_is_refused_naming_the_first_and_the_first_keeps_its_folder(tmp_path,
                                                                                                      fmu):
    fmu()
    longer = _scenario(tmp_path, lambda text: text.replace("duration_s = 2.0", "duration_s = 150.0"), name="l.toml")
    out = tmp_path / "out"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f".out.tmp-{dead.pid}-killed").mkdir()  # a killed writer's work folder
    command = [sys.executable, "-m", "dct_cosim.cli", "run", str(longer), "--out", str(out), "--quiet", "--no-plots"]
    first = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    lock = tmp_path / ".out.lock"
    for _ in range(200):  # until the first holds the folder
        if lock.is_file() and lock.read_text().strip():
            break
        time.sleep(0.05)
    seconds = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
    refusals = [second.communicate(timeout=120)[1] for second in seconds]
    assert first.poll() is None  # (the first was still writing when the others were refused)
    _, error = first.communicate(timeout=120)
    assert first.returncode == 0, error
    for second, message in zip(seconds, refusals, strict=True):
        assert second.returncode == 2
        assert f"another dct-cosim (process {first.pid}) is writing there" in message
    assert {"timeseries.csv", "timeseries.npz", "inputs.csv", "metrics.json"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / "metrics.json").read_text())["status"] == "ok"
    assert not lock.exists() and not list(tmp_path.glob(".out.tmp-*"))  # the lock and the leftovers gone


def test_a_folder_of_ones_own_files_is_no_result_and_a_link_is_written_through(tmp_path, fmu):
    fmu()
    scenario = _scenario(tmp_path)
    mine = tmp_path / "replay"
    mine.mkdir()
    (mine / "inputs.csv").write_text("time,throttle\n0,0.3\n")  # a replay being prepared: result file names
    assert main(["run", str(scenario), "--out", str(mine), "--quiet", "--no-plots"]) == 2
    assert [p.name for p in mine.iterdir()] == ["inputs.csv"] and "0.3" in (mine / "inputs.csv").read_text()
    # a link to a result folder on another disk: the result goes there, the link stays a link
    elsewhere = tmp_path / "disk" / "result"
    assert main(["run", str(scenario), "--out", str(elsewhere), "--quiet", "--no-plots"]) == 0
    first = (elsewhere / "metrics.json").read_text()
    link = tmp_path / "latest"
    link.symlink_to(elsewhere)
    assert main(["run", str(scenario), "--out", str(link), "--quiet", "--no-plots"]) == 0
    assert link.is_symlink() and link.resolve() == elsewhere.resolve()
    assert (elsewhere / "metrics.json").read_text() != first  # (its wall time differs: the new run)
    assert is_result_folder(elsewhere)
