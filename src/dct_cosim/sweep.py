"""Calibration sweeps: many runs of one scenario with varied parameters, on a local process
pool or a Dask cluster, into one table that a killed sweep resumes without repeating a run.

A sweep file (TOML):

    base = "upshift_1_2.toml"          # scenario, relative to this file
    design = "grid"                    # grid | list | random
    # runs = 64  seed = 1              # random designs: how many, and the seed
    [parameters]
    "calibration.upshift.inertia_phase_design_s" = { values = [0.5, 0.65, 0.8] }   # grid, list
    "calibration.launch.pid.kp" = { min = 0.05, max = 0.2 }                         # random

Parameter names are dotted paths into the scenario, vehicle or calibration file
(`scenario.road.extra_mass_kg`, `vehicle.plant.vehicle.m`, `calibration.upshift.ratio_pid.kp`,
list items as `calibration.upshift.on_coming_torque_ratio[1][0]`).
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
import sys
import time as clock
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dct_cosim.results import figure_png, write_atomic
from dct_cosim.scenario import ScenarioError, load_scenario

METRICS = ["completed", "shift_duration_s", "torque_phase_s", "inertia_phase_s", "peak_jerk_mps3", "vdv",
           "clutch_energy_J", "clutch1_energy_J", "clutch2_energy_J", "engine_flare_rpm", "min_engine_speed_rpm",
           "max_output_torque_Nm", "min_output_torque_Nm", "torque_phase_min_output_torque_ratio", "lock_time_s",
           "wall_s"]


class SweepError(ValueError):
    """A sweep file is malformed."""


@dataclass
class Sweep:
    """A validated sweep: the base scenario and every run's parameter values."""

    path: Path
    base: Path
    names: list[str]
    runs: list[dict[str, float]]


def _design(path: Path, data: dict) -> tuple[list[str], list[dict[str, float]]]:
    design = data.get("design", "grid")
    if design not in ("grid", "list", "random"):
        raise SweepError(f"{path}: key 'design': expected 'grid', 'list' or 'random', found {design!r}")
    parameters = data.get("parameters")
    if not isinstance(parameters, dict) or not parameters:
        raise SweepError(f"{path}: key 'parameters': expected a table of parameters to vary, found {parameters!r}")
    names = list(parameters)
    columns: list[list[float]] = []
    for name, spec in parameters.items():
        key = f"parameters.{name}"
        if not isinstance(spec, dict):
            raise SweepError(f"{path}: key '{key}': expected a table like {{ values = [...] }} or {{ min, max }}")
        if design == "random":
            low, high = spec.get("min"), spec.get("max")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)) or not low < high:
                raise SweepError(f"{path}: key '{key}': expected numbers min < max, found min={low!r}, max={high!r}")
            columns.append([float(low), float(high)])
        else:
            values = spec.get("values")
            if (not isinstance(values, list) or not values
                    or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)):
                raise SweepError(f"{path}: key '{key}.values': expected a non-empty list of numbers, found {values!r}")
            columns.append([float(v) for v in values])
    if design == "grid":
        runs = [dict(zip(names, combo, strict=True)) for combo in itertools.product(*columns)]
    elif design == "list":
        lengths = {len(c) for c in columns}
        if len(lengths) != 1:
            raise SweepError(f"{path}: key 'parameters': a list design needs equally long value lists, "
                             f"found lengths {sorted(lengths)}")
        runs = [dict(zip(names, combo, strict=True)) for combo in zip(*columns, strict=True)]
    else:
        count, seed = data.get("runs"), data.get("seed", 0)
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise SweepError(f"{path}: key 'runs': expected a positive number of runs, found {count!r}")
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise SweepError(f"{path}: key 'seed': expected an integer, found {seed!r}")
        # Latin hypercube: each parameter's range cut into `count` strata, one sample in each
        rng = np.random.default_rng(seed)
        samples = np.empty((count, len(names)))
        for j, (low, high) in enumerate(columns):
            strata = (rng.permutation(count) + rng.random(count)) / count
            samples[:, j] = low + strata * (high - low)
        runs = [dict(zip(names, map(float, row), strict=True)) for row in samples]
    return names, runs


def load_sweep(path: Path | str) -> Sweep:
    """Read a sweep file and check every run's scenario before any run starts."""
    path = Path(path).resolve()
    if not path.is_file():
        raise SweepError(f"{path}: file not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise SweepError(f"{path}: not valid TOML: {error}") from error
    unknown = sorted(set(data) - {"base", "design", "parameters", "runs", "seed"})
    if unknown:
        raise SweepError(f"{path}: unknown key '{unknown[0]}' (expected base, design, parameters, runs, seed)")
    base = data.get("base")
    if not isinstance(base, str):
        raise SweepError(f"{path}: key 'base': expected the path of the base scenario, found {base!r}")
    base_path = (path.parent / base).resolve()
    if not base_path.is_file():
        raise SweepError(f"{path}: key 'base': expected an existing scenario file, found '{base}' "
                         f"({base_path} does not exist)")
    names, runs = _design(path, data)
    for index, values in enumerate(runs):
        try:
            load_scenario(base_path, values)
        except ScenarioError as error:
            raise SweepError(f"{path}: run {index} ({values}) is not a valid scenario: {error}") from error
    return Sweep(path, base_path, names, runs)


# -- one run, in whichever process executes it ----------------------------------------------------

_PLANT = None  # one FMU instance per worker process, reused across its runs (fmi2Reset)


def _worker_plant():
    global _PLANT
    if _PLANT is None:
        from dct_cosim.master import make_plant

        _PLANT = make_plant()
    return _PLANT


def flatten_metrics(metrics: dict) -> dict[str, float]:
    """The sweep's metric columns from a run's metrics.json content."""
    shift = metrics["shifts"][0] if metrics["shifts"] else {}
    row = {name: metrics.get(name) for name in METRICS}
    row["completed"] = float(all(s["completed"] for s in metrics["shifts"])) if metrics["shifts"] else float("nan")
    row["shift_duration_s"] = shift.get("duration_s")
    row["torque_phase_s"] = shift.get("torque_phase_s")
    row["inertia_phase_s"] = shift.get("inertia_phase_s")
    row["torque_phase_min_output_torque_ratio"] = shift.get("torque_phase_min_output_torque_ratio")
    row["clutch_energy_J"] = metrics["clutch1_energy_J"] + metrics["clutch2_energy_J"]
    return {k: (float("nan") if v is None else float(v)) for k, v in row.items()}


def evaluate(base: str, values: dict[str, float]) -> dict[str, Any]:
    """Run the base scenario with `values`; never raises: a failure is a row with its error."""
    from dct_cosim.master import run
    from dct_cosim.metrics import compute_metrics

    try:
        scenario = load_scenario(base, values)
        result = run(scenario, plant=_worker_plant(), progress=False)
        metrics = compute_metrics(result)
        return {"status": result.status, "error": result.error or "", **flatten_metrics(metrics)}
    except Exception as error:  # a failed run is recorded, the sweep goes on
        return {"status": "failed", "error": f"{type(error).__name__}: {error}", **{m: float("nan") for m in METRICS}}


# -- executors ---------------------------------------------------------------------------------------

class Executor:
    """Runs `evaluate` calls on a local process pool or a Dask cluster; yields (key, row) as they finish."""

    def __init__(self, workers: int | None = None, scheduler: str | Any | None = None) -> None:
        self.scheduler = scheduler
        self.workers = workers or 1
        self._pool = None
        self._client = None

    def __enter__(self) -> Executor:
        if self.scheduler is not None:
            from dask.distributed import Client

            self._client = self.scheduler if hasattr(self.scheduler, "submit") else Client(self.scheduler)
        elif self.workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("fork"))
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._client is not None and self._client is not self.scheduler:
            self._client.close()

    def imap_unordered(self, base: str, jobs: Iterable[tuple[Any, dict]]) -> Iterable[tuple[Any, dict]]:
        jobs = list(jobs)
        if self._client is not None:
            from dask.distributed import as_completed

            futures = {self._client.submit(evaluate, base, values, pure=False): key for key, values in jobs}
            for future in as_completed(futures):
                yield futures[future], future.result()
        elif self._pool is not None:
            from concurrent.futures import as_completed

            futures = {self._pool.submit(evaluate, base, values): key for key, values in jobs}
            for future in as_completed(futures):
                yield futures[future], future.result()
        else:
            for key, values in jobs:
                yield key, evaluate(base, values)

    def map(self, base: str, values: list[dict]) -> list[dict]:
        """Rows in the order of `values` (for optimisers)."""
        rows: dict[int, dict] = dict(self.imap_unordered(base, enumerate(values)))
        return [rows[i] for i in range(len(values))]


# -- the table -------------------------------------------------------------------------------------

def _columns(sweep: Sweep) -> list[str]:
    return ["run", "status", "error", *sweep.names, *METRICS]


def _line(columns: list[str], row: dict) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(
        [repr(row[c]) if isinstance(row[c], float) else row[c] for c in columns])
    return buffer.getvalue()


def read_table(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _prepare_table(path: Path, columns: list[str], resume: bool) -> set[int]:
    """Create the table, or on resume drop a half-written last line and return the runs done."""
    if path.exists():
        if not resume:
            raise SweepError(f"{path} exists: use --resume to continue that sweep, or another --out")
        text = path.read_text()
        if not text.endswith("\n"):  # a sweep killed in the middle of a line
            text = text[: text.rfind("\n") + 1]
            write_atomic(path, text.encode())
        header = text.splitlines()[0].split(",") if text else []
        if header != columns:
            raise SweepError(f"{path}: its columns are not this sweep's ({header} != {columns})")
        return {int(row["run"]) for row in read_table(path)}
    write_atomic(path, (",".join(columns) + "\n").encode())
    return set()


def run_sweep(sweep: Sweep, out_dir: Path | str, workers: int | None = None, scheduler: Any = None,
              resume: bool = False, progress: bool | None = None) -> Path:
    """Run every run not yet in out_dir/sweep.csv; rows are appended as runs finish."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "sweep.csv"
    columns = _columns(sweep)
    done = _prepare_table(table, columns, resume)
    pending = [(i, values) for i, values in enumerate(sweep.runs) if i not in done]
    show = sys.stderr.isatty() if progress is None else progress
    started, finished, failures = clock.perf_counter(), 0, 0
    with Executor(workers, scheduler) as executor, table.open("a") as handle:
        for index, row in executor.imap_unordered(str(sweep.base), pending):
            line = _line(columns, {"run": index, **sweep.runs[index], **row})
            handle.write(line)  # one write per row, flushed and synced before the next
            handle.flush()
            os.fsync(handle.fileno())
            finished += 1
            failures += row["status"] != "ok"
            if show:
                elapsed = clock.perf_counter() - started
                left = elapsed / finished * (len(pending) - finished)
                sys.stderr.write(f"\r{len(done) + finished}/{len(sweep.runs)} runs, {failures} failed, "
                                 f"about {left:.0f} s left   ")
                sys.stderr.flush()
    if show:
        sys.stderr.write("\n")
    write_summary_plots(sweep, table, out)
    return table


# -- summary plots ------------------------------------------------------------------------------------

def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in every column (all minimised)."""
    keep = []
    for i, p in enumerate(points):
        dominated = np.any(np.all(points <= p, axis=1) & np.any(points < p, axis=1))
        if not dominated:
            keep.append(i)
    return np.array(keep, dtype=int)


def write_summary_plots(sweep: Sweep, table: Path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_table(table) if r["status"] == "ok"]
    if not rows:
        return
    metrics = ["shift_duration_s", "peak_jerk_mps3", "vdv", "clutch_energy_J", "engine_flare_rpm",
               "min_engine_speed_rpm"]
    metrics = [m for m in metrics if any(math.isfinite(float(r[m])) for r in rows)]
    figure, axes = plt.subplots(len(metrics), len(sweep.names), figsize=(3.2 * len(sweep.names), 2.4 * len(metrics)),
                                squeeze=False)
    for i, metric in enumerate(metrics):
        for j, name in enumerate(sweep.names):
            axis = axes[i, j]
            axis.plot([float(r[name]) for r in rows], [float(r[metric]) for r in rows], ".", ms=4)
            axis.set_xlabel(name.rsplit(".", 1)[-1], fontsize=7)
            axis.set_ylabel(metric, fontsize=7)
            axis.tick_params(labelsize=7)
            axis.grid(True, lw=0.3)
    figure.tight_layout()
    write_atomic(out / "sweep_metrics.png", figure_png(figure, dpi=90))

    trade = np.array([[float(r["shift_duration_s"]), float(r["peak_jerk_mps3"]), float(r["clutch_energy_J"])]
                      for r in rows])
    trade = trade[np.all(np.isfinite(trade), axis=1)]
    if len(trade):
        front = pareto_front(trade)
        figure, axis = plt.subplots(figsize=(6, 4.5))
        scatter = axis.scatter(trade[:, 0], trade[:, 1], c=trade[:, 2] / 1e3, s=14, cmap="viridis")
        axis.scatter(trade[front, 0], trade[front, 1], facecolors="none", edgecolors="r", s=60, label="trade-off front")
        figure.colorbar(scatter, label="clutch energy [kJ]")
        axis.set_xlabel("shift duration [s]")
        axis.set_ylabel("peak jerk [m/s3]")
        axis.legend(fontsize=8)
        axis.grid(True, lw=0.3)
        figure.tight_layout()
        write_atomic(out / "sweep_front.png", figure_png(figure))


