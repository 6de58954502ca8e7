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

from dct_cosim.cli import main
from dct_cosim.scenario import SCENARIO_DIR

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


def _target(folder: Path, kind: str, link: bool, inputs: list[Path], result: Path) -> Path:
    """Make what --out is to be, in `folder`."""
    target = folder / "out"
    if kind == "empty":
        target.mkdir()
    elif kind == "file":
        target.write_text("my notes\n")
    elif kind == "foreign":
        target.mkdir()
        (target / "notes.txt").write_text("mine\n")
    elif kind == "result":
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
    if kind in refused[command]:
        assert code == 2, f"{command} --out {kind} (link {link}): exit {code}"  # not written into, nor over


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
        pytest.skip("mounting a tmpfs needs root here")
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
