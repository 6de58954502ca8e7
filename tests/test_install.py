"""The package as a wheel installs it: built by `python -m build` (the wheel from the sdist), installed
apart from the source tree, run from an empty folder. Its data (the Modelica library, the FMU's target and
runtime, the scenarios) come from the wheel, its builds go to the cache folder, and its runs equal the
source tree's. (.ci/run also installs the compiled wheel into a new virtual environment and runs it.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import dask_cluster, module_or_skip

from dct_cosim.resources import BUNDLED, DATA_ROOT, SOURCE_CHECKOUT

REPOSITORY = Path(__file__).resolve().parents[1]


def _tracked(folder: str) -> list[str]:
    """The files of a bundled folder as the repository has them (git's list where it is a clone)."""
    if (REPOSITORY / ".git").exists():
        listed = subprocess.run(["git", "ls-files", "-z", folder], cwd=REPOSITORY, capture_output=True, check=True)
        return sorted(name for name in listed.stdout.decode().split("\0") if name)
    return sorted(p.relative_to(REPOSITORY).as_posix() for p in (REPOSITORY / folder).rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel of the source tree, pure Python (the compiled one is .ci/run's: the same files
    beside the compiled modules, and a minute of mypyc)."""
    if not SOURCE_CHECKOUT:
        pytest.skip("the tests run from a source tree: there is no tree to build a wheel of")
    module_or_skip("build", "pip install build")
    dist = tmp_path_factory.mktemp("dist")
    stamp = REPOSITORY / "src" / "dct_cosim" / "compiled.json"  # the editable install's record
    recorded = stamp.read_bytes() if stamp.is_file() else None
    done = subprocess.run([sys.executable, "-m", "build", "-o", str(dist), str(REPOSITORY)], capture_output=True,
                          text=True, timeout=900, env={**os.environ, "DCT_COSIM_PURE_PYTHON": "1"})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    # the sdist is made in the tree: it leaves the tree's compiled modules and their record alone
    assert (stamp.read_bytes() if stamp.is_file() else None) == recorded
    return next(dist.glob("*.whl"))


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> dict[str, str]:
    """The environment of a process that imports the package from the installed wheel (its
    dependencies from this one's), its build folder a new user cache folder."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
                   check=True, capture_output=True, timeout=300)
    cache = tmp_path_factory.mktemp("cache")
    env = {**os.environ, "PYTHONPATH": str(target), "XDG_CACHE_HOME": str(cache)}
    env.pop("DCT_COSIM_CACHE", None)
    return env


def _cli(env: dict[str, str], cwd: Path, *arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dct_cosim", *arguments], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def test_the_wheel_carries_every_file_of_the_bundled_folders(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for folder in BUNDLED:
        tracked = _tracked(folder)
        assert tracked, folder
        missing = [name for name in tracked if f"dct_cosim/data/{name}" not in names]
        assert missing == [], f"{wheel.name} lacks {missing[:5]}"
    assert not any(name.startswith("dct_cosim/data/fmu/build") for name in names)


def test_the_installed_package_reads_its_data_from_the_wheel_and_builds_in_the_user_cache(installed, tmp_path):
    probe = ("import dct_cosim, json; from dct_cosim import resources; print(json.dumps([dct_cosim.__file__, "
             "str(resources.DATA_ROOT), resources.SOURCE_CHECKOUT, str(resources.BUILD_DIR)]))")
    done = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=installed, capture_output=True, text=True,
                          check=True)
    package, data, checkout, build = json.loads(done.stdout)
    site = installed["PYTHONPATH"]
    assert package.startswith(site) and data == str(Path(site) / "dct_cosim" / "data") and not checkout
    assert build == str(Path(installed["XDG_CACHE_HOME"]) / "dct-cosim")
    assert Path(DATA_ROOT) != Path(data)


@pytest.mark.fmu  # builds the FMU itself
def test_a_run_from_the_wheel_in_an_empty_folder_equals_the_source_trees(installed, tmp_path):
    from dct_cosim.analysis.metrics import compute_metrics
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario
    from dct_cosim.resources import SCENARIO_DIR

    done = _cli(installed, tmp_path, "run", "upshift_1_2_short", "--quiet", "--no-plots")  # a bundled one by name
    assert done.returncode == 0, done.stderr
    assert (Path(installed["XDG_CACHE_HOME"]) / "dct-cosim" / "Driveline.fmu").is_file()
    from_wheel = json.loads((tmp_path / "results" / "upshift_1_2_short" / "metrics.json").read_text())
    here = json.loads(json.dumps(compute_metrics(run(load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml"),
                                                     progress=False)), default=str))
    for metrics in (from_wheel, here):
        metrics.pop("wall_s")
    assert from_wheel["status"] == "ok" and from_wheel == here


def test_a_users_scenario_beside_the_users_own_vehicle_runs_from_the_wheel(installed, tmp_path):
    listed = _cli(installed, tmp_path, "scenarios")
    assert listed.returncode == 0 and "battery/kickdown_6_3" in listed.stdout and "vehicles/" not in listed.stdout
    assert _cli(installed, tmp_path, "init", "mine").returncode == 0
    again = _cli(installed, tmp_path, "init", "mine")  # nothing replaced
    assert again.returncode == 2 and "is not empty" in again.stderr
    # the user's own car (heavier) and scenario in a folder of their own, named by relative paths
    own = tmp_path / "project"
    own.mkdir()
    vehicle = (tmp_path / "mine" / "vehicles" / "focus.toml").read_text()
    assert '"vehicle.m" = 1400.0' in vehicle
    (own / "heavy_car.toml").write_text(vehicle.replace('"vehicle.m" = 1400.0', '"vehicle.m" = 1700.0'))
    (own / "calibration.toml").write_text((tmp_path / "mine" / "calibration" / "focus.toml").read_text())
    scenario = (tmp_path / "mine" / "upshift_1_2_short.toml").read_text()
    scenario = scenario.replace('vehicle = "vehicles/focus.toml"', 'vehicle = "heavy_car.toml"')
    scenario = scenario.replace('calibration = "calibration/focus.toml"', 'calibration = "calibration.toml"')
    (own / "heavy.toml").write_text(scenario)
    for name, folder in (("copy", tmp_path / "mine" / "upshift_1_2_short.toml"), ("heavy", own / "heavy.toml")):
        done = _cli(installed, tmp_path, "run", str(folder), "--quiet", "--no-plots", "--out", name)
        assert done.returncode == 0, done.stderr
    copy, heavy_run = (json.loads((tmp_path / name / "metrics.json").read_text()) for name in ("copy", "heavy"))
    assert heavy_run["final_vehicle_speed_kmh"] < copy["final_vehicle_speed_kmh"]  # 300 kg more, the same pedal


def test_bad_input_from_the_wheel_names_what_to_do(installed, tmp_path):
    missing = _cli(installed, tmp_path, "run", "nowhere.toml")
    assert missing.returncode == 2 and "nowhere.toml: file not found" in missing.stderr
    unknown = _cli(installed, tmp_path, "run", "no_such_scenario")
    assert unknown.returncode == 2 and "dct-cosim scenarios lists them" in unknown.stderr
    # a build folder that cannot be written (under a file: what a read-only folder is to root, too)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    unwritable = _cli({**installed, "DCT_COSIM_CACHE": str(blocker / "cache")}, tmp_path, "build")
    assert unwritable.returncode == 2, unwritable.stderr
    assert "cannot write the build folder" in unwritable.stderr and "DCT_COSIM_CACHE" in unwritable.stderr
    if os.geteuid() != 0:  # permissions stop everyone but root
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o555)
        refused = _cli({**installed, "DCT_COSIM_CACHE": str(locked)}, tmp_path, "build")
        assert refused.returncode == 2 and "DCT_COSIM_CACHE" in refused.stderr
    # no C compiler and no FMU built yet: said, with the package to install
    no_cc = _cli({**installed, "CC": "no-such-cc", "DCT_COSIM_CACHE": str(tmp_path / "new_cache")}, tmp_path,
                 "run", "upshift_1_2_short", "--quiet", "--no-plots", "--out", "r")
    assert no_cc.returncode == 2 and "C compiler 'no-such-cc' not found" in no_cc.stderr
    assert "apt-get install gcc" in no_cc.stderr


@pytest.mark.fmu  # builds the FMU itself
def test_a_sweep_on_dask_workers_that_run_the_installed_wheel(installed, tmp_path):
    # scheduler, workers and the CLI all import the package from the wheel: the workers build their
    # FMU from the wheel's Modelica library into their own cache folder (a source tree's package
    # would build into the tree's fmu/build), and every row is the run done by the source tree
    from dct_cosim.studies.executors import evaluate
    from dct_cosim.studies.sweep import load_sweep, read_table

    assert _cli(installed, tmp_path, "init", "mine").returncode == 0
    workers_cache = tmp_path / "workers_cache"
    with dask_cluster(tmp_path, env={**installed, "XDG_CACHE_HOME": str(workers_cache)}) as (address, _):
        done = _cli(installed, tmp_path, "sweep", "mine/sweeps/upshift_ramps.toml", "--scheduler", address,
                    "--out", "swept")
    assert done.returncode == 0, done.stderr
    assert (workers_cache / "dct-cosim" / "Driveline.fmu").is_file()
    sweep = load_sweep(tmp_path / "mine" / "sweeps" / "upshift_ramps.toml")
    rows = {int(row["run"]): row for row in read_table(tmp_path / "swept" / "sweep.csv")}
    assert sorted(rows) == list(range(len(sweep.runs)))
    for index in (0, len(sweep.runs) - 1):
        alone = evaluate(str(sweep.base), sweep.runs[index])
        assert rows[index]["status"] == alone["status"] == "ok", rows[index]["error"]
        assert rows[index]["shift_duration_s"] == repr(alone["shift_duration_s"])
