"""A suite's cases run (on local workers or a Dask cluster) and stored as baselines: each case's
metrics and signals and what made them (the dct-cosim version and a digest of its code, the
FMU's SHA-256, the SHA-256 of each file the scenario reads), a folder written whole."""

from __future__ import annotations

import functools
import hashlib
import json
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from dct_cosim.analysis.compare import Trace
from dct_cosim.files import finite_json, write_atomic
from dct_cosim.folders import FolderKind, atomic_folder, check_owned_folder
from dct_cosim.studies.suites.file import Suite, SuiteError, relative_path

FORMAT = 1                        # of a baseline folder
BASELINE_FILE = "baseline.json"   # a baseline folder's index and marker


@dataclass
class CaseRun:
    """What a case's run gave: its status, metrics (as metrics.json holds them) and signals, and
    what made it; `problem` says why there is nothing (the scenario or the FMU could not be used)."""

    status: str
    error: str
    metrics: dict
    time: np.ndarray
    signals: dict[str, np.ndarray]
    provenance: dict
    wall_s: float
    problem: str | None = None


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@functools.cache
def code_identity() -> dict[str, str]:
    """The dct-cosim that makes a run: its version and a digest of all of its Python code (two
    installs of one version with other code are two dct-cosims)."""
    import dct_cosim

    package = Path(dct_cosim.__file__).resolve().parent
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode() + b"\0" + source.read_bytes())
    return {"version": dct_cosim.__version__, "code_sha256": digest.hexdigest()}


def scenario_files(scenario: Any) -> list[Path]:
    """The files a scenario reads: itself, its vehicle, its calibration, its cycle."""
    files = [scenario.path, scenario.vehicle.path, scenario.calibration_path]
    if scenario.cycle is not None:
        files.append(scenario.cycle.path)
    return list(dict.fromkeys(Path(f).resolve() for f in files))


def lost_case(why: str) -> CaseRun:
    return CaseRun("failed", why, {}, np.zeros(0), {}, {}, 0.0, problem=why)


def run_case(scenario_path: str, signals: list[str], fmu_path: str | None, folder: str) -> CaseRun:
    """Run one case; never raises: a case that cannot run says why in `problem`."""
    from dct_cosim.analysis.metrics import compute_metrics
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario
    from dct_cosim.plants.build import build_fmu
    from dct_cosim.studies.executors import worker_plant

    start = time.perf_counter()
    try:
        scenario = load_scenario(scenario_path)
        model = scenario.vehicle.gearbox.model
        fmu = Path(fmu_path) if fmu_path else build_fmu(model)
        result = run(scenario, plant=worker_plant(model, fmu_path), progress=False)
        # as metrics.json holds them: what is compared with a stored baseline went through JSON too
        metrics = json.loads(json.dumps(finite_json(compute_metrics(result)), default=float))
        provenance = {"dct_cosim": dict(code_identity()), "fmu": {"name": fmu.name, "sha256": _digest(fmu)},
                      "files": {relative_path(f, Path(folder)): _digest(f) for f in scenario_files(scenario)}}
        return CaseRun(result.status, result.error or "", metrics, np.array(result.time),
                       {name: np.array(result.signal(name)) for name in signals}, provenance,
                       time.perf_counter() - start)
    except Exception as error:  # the case is an error of the check, the others go on
        return CaseRun("failed", "", {}, np.zeros(0), {}, {}, time.perf_counter() - start,
                       problem=f"{type(error).__name__}: {error}")


def run_cases(suite: Suite, workers: int | None = None, scheduler: Any = None,
              progress: bool = True) -> dict[str, CaseRun]:
    """Every case of the suite, on local workers or a Dask cluster."""
    from dct_cosim.studies.executors import Executor

    fmu = str(suite.fmu) if suite.fmu else None
    jobs = [(name, (str(path), suite.signals, fmu, str(suite.path.parent))) for name, path in suite.cases.items()]
    runs: dict[str, CaseRun] = {}
    with Executor(workers, scheduler) as executor:
        for name, case in executor.each(run_case, jobs, lost_case):
            runs[name] = case
            if progress:
                print(f"  [{len(runs)}/{len(jobs)}] {name}: {case.problem or case.status} ({case.wall_s:.1f} s)",
                      file=sys.stderr, flush=True)
    return {name: runs[name] for name in suite.cases}


# -- baselines --------------------------------------------------------------------------------------

def _is_baseline(folder: Path) -> bool:
    return (folder / BASELINE_FILE).is_file()


BASELINE_FOLDER = FolderKind(
    lambda out: check_owned_folder(out, "baselines", {BASELINE_FILE, "cases"}, _is_baseline, "--out "),
    frozenset({BASELINE_FILE, "cases"}), BASELINE_FILE)


def write_baselines(suite: Suite, runs: dict[str, CaseRun], out_dir: Path | str) -> Path:
    """Store each case's metrics and signals and what made them, as one folder (written whole:
    an earlier baseline there is replaced only once the new one is complete)."""
    cases = {}
    with atomic_folder(out_dir, BASELINE_FOLDER) as work:
        for index, (name, case) in enumerate(runs.items()):
            folder = f"cases/{index:03d}_{Path(name).name}"
            (work / folder).mkdir(parents=True)
            write_atomic(work / folder / "metrics.json", (json.dumps(case.metrics, indent=1) + "\n").encode())
            arrays: dict[str, Any] = {"time": case.time, **case.signals}
            with open(work / folder / "signals.npz", "wb") as stream:
                np.savez_compressed(stream, **arrays)
            cases[name] = {"folder": folder, "scenario": relative_path(suite.cases[name], suite.path.parent),
                           "status": case.status, "error": case.error, "wall_s": round(case.wall_s, 3),
                           "provenance": case.provenance}
        index_data = {"format": FORMAT, "suite": suite.name, "suite_file": suite.path.name,
                      "made": datetime.now(UTC).isoformat(timespec="seconds"),
                      "signals": suite.signals, "cases": cases}
        write_atomic(work / BASELINE_FILE, (json.dumps(index_data, indent=1) + "\n").encode())
    return Path(out_dir)


@dataclass
class Baseline:
    """One case's stored baseline."""

    status: str
    error: str
    metrics: dict
    trace: Trace
    provenance: dict


def read_baselines(folder: Path | str) -> tuple[dict, dict[str, Baseline]]:
    """A baseline folder's index and its cases."""
    folder = Path(folder)
    index_path = folder / BASELINE_FILE
    if not index_path.is_file():
        raise SuiteError(f"--baselines {folder}: no {BASELINE_FILE} (make them with: dct-cosim baseline SUITE "
                         f"--out {folder})")
    try:
        index = json.loads(index_path.read_text())
        if index.get("format") != FORMAT:
            raise SuiteError(f"{index_path}: baseline format {index.get('format')!r}, this dct-cosim reads {FORMAT}")
        cases = {}
        for name, entry in index["cases"].items():
            case = folder / entry["folder"]
            with np.load(case / "signals.npz") as data:
                signals = {key: np.array(data[key]) for key in data.files if key != "time"}
                trace = Trace(f"baseline {name}", np.array(data["time"]), signals)
            cases[name] = Baseline(entry["status"], entry.get("error", ""),
                                   json.loads((case / "metrics.json").read_text()), trace, entry["provenance"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise SuiteError(f"--baselines {folder}: not a readable baseline folder ({type(error).__name__}: "
                         f"{error})") from error
    return index, cases
