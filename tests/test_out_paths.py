"""Every command's --out, whatever a user points it at: a command writes only into its output (or
says why not, exit 2, nothing written), and no file outside it changes, its inputs least of all.

Every command against every kind of --out: missing, an empty folder, a file, a folder of
someone's files, a run's result folder, one of the command's inputs, a folder inside a file, a
folder under missing ones, and a symlink to each (a dangling one to the missing ones)."""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import pytest
from conftest import missing

from dct_cosim.analysis.results import RESULT_FILES
from dct_cosim.cli import main
from dct_cosim.resources import SCENARIO_DIR

KINDS = ("missing", "empty", "file", "foreign", "result", "input_file", "under_file", "nested_missing")


def _snapshot(root: Path) -> dict[str, str]:
    """Every file under `root` (not following links) with its content's digest."""
    files = {}
    for folder, _, names in os.walk(root):
        for name in names:
            path = Path(folder) / name
            if not path.is_symlink():
                files[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return files


@pytest.fixture(scope="module")
def world(tmp_path_factory, fmu):
    """A short scenario (its own copy of the vehicle and calibration) and a run's result folder."""
    fmu()
    base = tmp_path_factory.mktemp("world")
    for name in ("vehicles/focus.toml", "calibration/focus.toml"):
        (base / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(SCENARIO_DIR / name, base / name)
    scenario = base / "short.toml"
    scenario.write_text('name = "short"\nvehicle = "vehicles/focus.toml"\ncalibration = "calibration/focus.toml"\n'
                        'duration_s = 0.05\n[driver]\nthrottle = [[0.0, 0.2]]\n')
    result = base / "result"
    assert main(["run", str(scenario), "--out", str(result), "--quiet", "--no-plots"]) == 0
    return base, scenario, result


def _made(target: Path, kind: str) -> Path:
    """An empty folder, a file of someone's notes or a folder of them at `target`, as `kind` says."""
    if kind == "empty":
        target.mkdir()
    elif kind == "file":
        target.write_text("my notes\n")
    elif kind == "foreign":
        target.mkdir()
        (target / "notes.txt").write_text("mine\n")
    return target


def _target(folder: Path, kind: str, link: bool, inputs: list[Path], result: Path) -> Path:
    """Make what --out is to be, in `folder`."""
    target = _made(folder / "out", kind)
    if kind == "result":
        shutil.copytree(result, target)
    elif kind == "input_file":
        target = inputs[0]
    elif kind == "under_file":
        (folder / "a_file").write_text("x\n")
        target = folder / "a_file" / "out"
    elif kind == "nested_missing":
        target = folder / "deeper" / "still" / "out"
    if link:
        pointer = folder / "link"
        pointer.symlink_to(target)
        return pointer
    return target


@pytest.mark.parametrize("link", [False, True], ids=["path", "symlink"])
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("command", ["run", "compare", "export-reference-plant"])
def test_a_command_writes_only_into_its_out(world, tmp_path_factory, command, kind, link):
    base, scenario, result = world
    folder = tmp_path_factory.mktemp("case")
    inputs = {"run": [scenario], "compare": [result], "export-reference-plant": [scenario]}[command]
    out = _target(folder, kind, link, inputs, result)
    arguments = {"run": ["run", str(scenario), "--quiet", "--no-plots"],
                 "compare": ["compare", str(result), str(result)],
                 "export-reference-plant": ["export-reference-plant"]}[command]
    if command == "export-reference-plant" and kind in ("missing", "nested_missing"):
        out = out.with_suffix(".fmu") if not link else out  # (an FMU's name ends in .fmu)
    before = {**_snapshot(base), **_snapshot(folder)}
    target_was = out.resolve()
    code = main([*arguments, "--out", str(out)])
    assert code in (0, 1, 2)
    after = {**_snapshot(base), **_snapshot(folder)}
    changed = {path for path in set(before) | set(after) if before.get(path) != after.get(path)}
    inside = {path for path in changed if Path(path).resolve().is_relative_to(target_was)
              or Path(path).resolve() == target_was}
    assert changed == inside, f"{command} --out {kind} (link {link}) changed {sorted(changed - inside)[:3]}"
    for path in inputs:  # never an input
        assert str(path) not in changed
    if code == 2:
        assert not changed, f"{command} --out {kind} (link {link}) refused but wrote {sorted(changed)[:3]}"
    refused = {"run": ("file", "foreign", "input_file", "under_file"),  # a result folder replaces what is there
               "compare": ("file", "input_file", "under_file", "result"),  # it adds its two files to a folder
               "export-reference-plant": ("file", "foreign", "result", "empty", "input_file", "under_file")}
    link_without_suffix = command == "export-reference-plant" and link  # the link's name is no FMU's
    if kind in refused[command] or link_without_suffix:
        assert code == 2, f"{command} --out {kind} (link {link}): exit {code}"  # not written into, nor over
    else:  # every other --out is written, where the path resolves
        assert code == 0, f"{command} --out {kind} (link {link}): exit {code}"
        assert changed and all(Path(path).resolve().is_relative_to(target_was) or Path(path).resolve() == target_was
                               for path in changed), f"{command} --out {kind} (link {link}) wrote nothing there"


def test_a_mount_point_is_written_in_place(world, tmp_path):
    # a Docker volume (docker run -v $PWD/results:/results): the folder cannot be replaced by a
    # rename, so the result's files replace the old ones one by one
    import json
    import subprocess

    base, scenario, _ = world
    mount = tmp_path / "volume"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(mount)],
                                           capture_output=True).returncode != 0:
        missing("mounting a tmpfs (a volume's mount point)", "run the tests as root, where mount works")
    try:
        arguments = ["run", str(scenario), "--quiet", "--no-plots", "--out", str(mount)]
        assert main(arguments) == 0
        assert json.loads((mount / "metrics.json").read_text())["status"] == "ok"
        first = (mount / "timeseries.npz").stat().st_mtime_ns
        assert main([*arguments, "--format", "npz"]) == 0  # again, fewer files: the CSVs of the first go
        names = sorted(p.name for p in mount.iterdir())
        assert "timeseries.csv" not in names and "timeseries.npz" in names and not any(n.startswith(".") for n in names)
        assert (mount / "timeseries.npz").stat().st_mtime_ns >= first
        (mount / "notes.txt").write_text("mine\n")
        assert main(arguments) == 2  # someone's file in it: refused, untouched
        assert (mount / "notes.txt").read_text() == "mine\n"
    finally:
        subprocess.run(["umount", str(mount)], check=False)


# -- a property test: random --out spellings for every command that writes ------------------------

OUTPUTS = {  # the names each command writes (an existing file of another name is never replaced)
    "run": RESULT_FILES,
    "sweep": {"sweep.csv", "sweep.design.json", "sweep_metrics.png", "sweep_front.png"},
    "calibrate": {"focus_tuned.toml", "focus_tuned.report.json"},
    "compare": {"comparison.json", "comparison.png"},
    "ssp": {"out.ssp", "link.ssp", "chain.ssp"},
    "export-controller": {"Controller.fmu", "Driver.fmu"},
    "export-reference-plant": {"out.fmu", "link.fmu", "chain.fmu"},
    "drives": {"drives.json"},
}
WRITABLE = ("missing", "nested_missing")  # --out of every command may be a new path
WRITES_A_FILE = {"ssp": ".ssp", "export-reference-plant": ".fmu"}  # the others write into a folder
TARGETS = ("missing", "nested_missing", "empty", "file", "foreign", "result", "world", "under_file",
           "scenario", "vehicle", "calibration", "sweep_file", "problem", "the_fmu", "fmu_folder")


def _random_world(root: Path, result: Path) -> dict[str, Path]:
    """A fresh copy of everything a command reads, with a user's notes beside it."""
    world = root / "world"
    for name in ("vehicles/focus.toml", "calibration/focus.toml"):
        (world / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(SCENARIO_DIR / name, world / name)
    (world / "short.toml").write_text(
        'name = "short"\nvehicle = "vehicles/focus.toml"\ncalibration = "calibration/focus.toml"\n'
        'duration_s = 0.05\n[driver]\nthrottle = [[0.0, 0.2]]\n')
    (world / "shift.toml").write_text(
        'name = "shift"\nvehicle = "vehicles/focus.toml"\ncalibration = "calibration/focus.toml"\n'
        'duration_s = 1.3\nschedule = false\n[start]\ngear = 1\nvehicle_speed_kmh = 22.0\n'
        '[driver]\nthrottle = [[0.0, 0.3]]\n[[shift]]\ntime_s = 0.05\nto_gear = 2\n')
    (world / "grid.toml").write_text('base = "short.toml"\n[parameters]\n'
                                     '"calibration.launch.pid.kp" = { values = [0.1, 0.2] }\n')
    (world / "tune.toml").write_text(
        'base = "shift.toml"\noutput = "focus_tuned.toml"\nseed = 1\nmax_generations = 1\npopulation = 1\n'
        '[parameters]\n"power_on_upshift.inertia_phase_design_s" = { min = 0.2, max = 0.4 }\n'
        '[objective]\nshift_duration_s = 1.0\n')
    (world / "notes.txt").write_text("mine\n")
    shutil.copytree(result, world / "result")
    return {"scenario": world / "short.toml", "vehicle": world / "vehicles" / "focus.toml",
            "calibration": world / "calibration" / "focus.toml", "sweep_file": world / "grid.toml",
            "problem": world / "tune.toml", "result": world / "result", "world": world}


def _random_target(rng, case: Path, world: dict[str, Path], kind: str, command: str) -> Path:
    from dct_cosim.resources import BUILD_DIR

    if kind in world:
        return world[kind]
    if kind == "the_fmu":
        return BUILD_DIR / "Driveline.fmu"
    if kind == "fmu_folder":
        return BUILD_DIR
    own = {"ssp": "out.ssp", "export-reference-plant": "out.fmu"}.get(command)  # a file of its kind, mostly
    name = rng.choice([own, own, "out"] if own else ["out", "out", "out.ssp", "out.fmu"])
    target = {"missing": case / name, "nested_missing": case / "deeper" / "still" / name,
              "empty": case / name, "file": case / name, "foreign": case / name,
              "under_file": case / "a_file" / name}[kind]
    if kind == "under_file":
        (case / "a_file").write_text("x\n")
    return _made(target, kind)


def _spelled(rng, case: Path, target: Path) -> str:
    """`target` as a user might type it: through zero, one or two symlinks, absolute, relative to
    the working folder (`case`) or with a detour through `..`."""
    for name in rng.sample(["link", "chain"], rng.choice([0, 0, 1, 2])):
        pointer = case / (name + target.suffix)
        pointer.symlink_to(target)
        target = pointer
    spelling = rng.choice(["absolute", "relative", "detour"])
    if spelling == "relative":
        return os.path.relpath(target, case)
    if spelling == "detour":
        return str(target.parent / "." / ".." / target.parent.name / target.name)
    return str(target)


def _arguments(command: str, world: dict[str, Path]) -> list[str]:
    return {"run": ["run", str(world["scenario"]), "--quiet", "--no-plots"],
            "sweep": ["sweep", str(world["sweep_file"]), "--workers", "1"],
            "calibrate": ["calibrate", str(world["problem"])],
            "compare": ["compare", str(world["result"]), str(world["result"])],
            "ssp": ["ssp", "--vehicle", str(world["vehicle"])],
            "export-controller": ["export-controller", str(world["scenario"])],
            "export-reference-plant": ["export-reference-plant"],
            "drives": ["drives", "--count", "1", "--duration", "0.3", "--quiet"]}[command]


@pytest.mark.parametrize("seed", range(int(os.environ.get("OUT_PATH_CASES", "60"))))
def test_random_out_paths_never_change_an_input_or_someone_elses_file(world, tmp_path, monkeypatch, seed):
    # for a random command, --out a random existing or missing thing, spelled at random: no input
    # changes, no existing file of a name that is not the command's output is replaced or removed,
    # nothing is written outside the output, a refusal writes nothing, a success writes its output
    # where the path resolves to (OUT_PATH_CASES=300 for a longer battery)
    import random

    from dct_cosim.resources import BUILD_DIR

    rng = random.Random(seed)
    _, _, result = world
    command = rng.choice(sorted(OUTPUTS))
    kind = rng.choice(TARGETS)
    paths = _random_world(tmp_path, result)
    case = tmp_path / "case"
    case.mkdir()
    target = _random_target(rng, case, paths, kind, command)
    out = _spelled(rng, case, target)
    monkeypatch.chdir(case)
    watched = (tmp_path, BUILD_DIR)
    before = {k: v for root in watched for k, v in _snapshot(root).items()}
    resolved = Path(os.path.realpath(case / out))
    code = main([*_arguments(command, paths), "--out", out])
    after = {k: v for root in watched for k, v in _snapshot(root).items()}
    label = f"seed {seed}: {command} --out {out} ({kind}) exit {code}"
    assert code in (0, 1, 2), label
    changed = {path for path in set(before) | set(after) if before.get(path) != after.get(path)}
    if code == 2:
        assert not changed, f"{label}: refused but wrote {sorted(changed)[:3]}"
    for path in changed:
        assert Path(path).resolve().is_relative_to(resolved) or Path(path).resolve() == resolved, \
            f"{label}: wrote outside its output: {path}"
        if path in before:
            assert Path(path).name in OUTPUTS[command], f"{label}: replaced or removed {path}"
    if command in WRITES_A_FILE:  # a new file of its kind's name
        writable = kind in WRITABLE and Path(out).suffix == WRITES_A_FILE[command]
    else:  # a new folder, or an empty one
        writable = kind in (*WRITABLE, "empty")
    if writable:
        assert code in (0, 1), f"{label}: refused a --out it can write"  # (1: a drive or a calibration failed)
    if code in (0, 1):
        assert any(Path(p).resolve() == resolved or Path(p).resolve().is_relative_to(resolved)
                   for p in changed), f"{label}: said it ran but wrote nothing where --out resolves"


def test_a_work_folder_removed_while_written_is_an_error_and_nothing_is_put_in_place(tmp_path):
    # (a temporary-files cleaner, another process): the writes after it would make the folder
    # again with part of the result; that part must never replace the old result
    from dct_cosim.analysis.results import RESULT_FOLDER
    from dct_cosim.files import write_atomic
    from dct_cosim.folders import atomic_folder

    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text('{"scenario": "old", "status": "ok"}\n')
    with pytest.raises(OSError, match="work folder was removed"), atomic_folder(out, RESULT_FOLDER) as work:
        write_atomic(work / "timeseries.csv", b"t\n0\n")
        shutil.rmtree(work)
        write_atomic(work / "metrics.json", b'{"scenario": "new", "status": "ok"}\n')
    assert (out / "metrics.json").read_text() == '{"scenario": "old", "status": "ok"}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # and no part-result left beside it
