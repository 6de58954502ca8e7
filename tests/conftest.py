"""Shared fixtures: FMUs built once per pytest run by the real pipeline."""

from __future__ import annotations

import contextlib
import importlib
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import NoReturn

import numpy as np
import pytest
from hypothesis import settings
from hypothesis.database import DirectoryBasedExampleDatabase

from dct_cosim.plants.build import build_fmu

# Hypothesis draws new examples in every run (no derandomize): from a seed drawn anew, or given with
# --hypothesis-seed=N or HYPOTHESIS_SEED=N to run the same examples again; the seed is printed at the
# top and the bottom of the run, and a failing example is kept in the example database
# (.hypothesis/examples), which replays it first the next time.
settings.register_profile("dct-cosim", derandomize=False, print_blob=True, database=DirectoryBasedExampleDatabase(
    str(Path(__file__).resolve().parents[1] / ".hypothesis" / "examples")))
settings.load_profile("dct-cosim")
HYPOTHESIS_SEED = pytest.StashKey[int]()


def pytest_configure(config):
    import hypothesis.core

    given = config.getoption("hypothesis_seed", None) or os.environ.get("HYPOTHESIS_SEED")
    seed = int(given) if given else random.SystemRandom().randrange(2**32)
    hypothesis.core.global_force_seed = seed
    config.stash[HYPOTHESIS_SEED] = seed


def pytest_report_header(config):
    return f"hypothesis seed {config.stash[HYPOTHESIS_SEED]} (the same examples again: HYPOTHESIS_SEED=N)"


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    terminalreporter.write_line(f"hypothesis seed {config.stash[HYPOTHESIS_SEED]}")


def pytest_collection_modifyitems(config, items):
    # a test that takes the `fmu` fixture (or one built on it) needs the built FMU: marked so,
    # `pytest -m "not fmu"` is the fast loop that builds nothing
    for item in items:
        if "fmu" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.fmu)


@pytest.fixture(autouse=True)
def _fmu_only_where_marked(request, monkeypatch):
    """A test not marked `fmu` that reaches for the FMU fails, naming the marker, so the fast
    loop stays fast and the marker true."""
    if request.node.get_closest_marker("fmu") is not None:
        return

    def refuse(*args, **kwargs):
        raise AssertionError(f"{request.node.nodeid} builds or loads the FMU: give it the `fmu` fixture or "
                             "mark it @pytest.mark.fmu")

    from dct_cosim import cli_commands
    from dct_cosim.cosim import master
    from dct_cosim.plants import build

    for module in (build, cli_commands, master):
        monkeypatch.setattr(module, "build_fmu", refuse)


HARNESS_DIR = Path(__file__).parent / "harness"  # small C programs that drive the FMU's C code
DRIVELINE_INPUTS = ["throttle", "clutch1_capacity", "clutch2_capacity", "gear_odd", "gear_even", "grade"]


@pytest.fixture(scope="session")
def fmu():
    """fmu(model) -> path of the FMU of a Modelica class, built on first use."""
    cache: dict[str, Path] = {}

    def get(model: str = "DCT.Driveline") -> Path:
        if model not in cache:
            cache[model] = build_fmu(model)
        return cache[model]

    return get


def launch_and_shift_inputs(step: float = 1e-3, stop: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """An open-loop launch in 1st, preselection of 2nd and a 1-2 clutch swap: (time, inputs)."""
    time = np.arange(0.0, stop, step)
    throttle = np.where(time < 0.2, 0.0, 0.35)
    ramp_up = np.clip((time - 0.3) / 1.0, 0.0, 1.0)
    swap = np.clip((time - 3.0) / 0.3, 0.0, 1.0)
    clutch1 = 120.0 * ramp_up * (1.0 - swap)
    clutch2 = 150.0 * swap
    gear_odd = np.ones_like(time)
    gear_even = np.where(time < 1.0, 0.0, 2.0)
    grade = np.zeros_like(time)
    return time, np.column_stack([throttle, clutch1, clutch2, gear_odd, gear_even, grade])


def missing(what: str, install: str) -> NoReturn:
    """An optional tool a test needs is not there: a skip that names it and how to install it, or,
    under CI (CI set), a failure, so that nothing silently stops being tested."""
    message = f"{what}: {install} (.ci/run installs it)"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


def ecospy_or_skip():
    """The Ecos importer, or a skip that says what is missing: the Python package, or the TBB
    library its native part loads (the Debian package libtbb12)."""
    try:
        import ecospy
    except ImportError:
        missing("Ecos is not installed", "pip install ecospy")
    except OSError as error:
        missing(f"Ecos cannot load its native library ({error})", "apt-get install libtbb12")
    return ecospy


def module_or_skip(name: str, install: str):
    """An optional Python module, or `missing`."""
    try:
        return importlib.import_module(name)
    except ImportError:
        missing(f"{name} is not installed", install)


def ecos_step(simulation, names, values, outputs) -> list[float]:
    """One step of an Ecos simulation of the model "plant": the inputs set by name (gear
    selections as integers), a step, the outputs read back."""
    for name, value in zip(names, values, strict=True):
        if name.startswith("gear_"):
            simulation.set_integer(f"plant::{name}", int(value))
        else:
            simulation.set_real(f"plant::{name}", float(value))
    simulation.step(1)
    return [simulation.get_real(f"plant::{name}") for name in outputs]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def dask_cluster(tmp_path: Path, workers: int = 1, env: dict[str, str] | None = None):
    """A `dask scheduler` and `workers` `dask worker` processes (two worker processes each) on
    loopback, as a user starts them, in this process's environment or `env`; yields the address and
    the worker commands' processes, each the leader of its own process group. Everything is
    stopped on the way out."""
    module_or_skip("dask.distributed", "pip install 'dask[distributed]'")
    address = f"tcp://127.0.0.1:{free_port()}"
    worker_tmp = tmp_path / "worker_tmp"
    worker_tmp.mkdir()
    env = dict(env or os.environ)
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", address.rsplit(":", 1)[1], "--no-dashboard"], env=env, **quiet)
    processes = [scheduler]
    try:
        time.sleep(2.0)
        for number in range(workers):
            processes.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2", "--nthreads", "1",
                 "--no-dashboard", "--local-directory", str(tmp_path / f"dask-space-{number}")],
                env={**env, "TMPDIR": str(worker_tmp)}, **quiet))
        yield address, processes[1:]
    finally:
        for process in reversed(processes):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGTERM)
        for process in processes:
            process.wait(timeout=30)
