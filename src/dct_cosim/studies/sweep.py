"""Calibration sweeps: many runs of one scenario with varied parameters, on a local process
pool or a Dask cluster, into one table that a killed sweep resumes without repeating a run.

A sweep file (TOML):

    base = "upshift_1_2.toml"          # scenario, relative to this file
    design = "grid"                    # grid | list | random
    # runs = 64  seed = 1              # random designs: how many, and the seed
    [parameters]
    "calibration.power_on_upshift.inertia_phase_design_s" = { values = [0.5, 0.65, 0.8] }   # grid, list
    "calibration.launch.pid.kp" = { min = 0.5, max = 2.0 }                          # random

Parameter names are dotted paths into the scenario, vehicle or calibration file
(`scenario.road.extra_mass_kg`, `vehicle.plant.vehicle.m`, `calibration.power_on_upshift.speed_pid.kp`,
list items as `calibration.power_on_upshift.on_coming_torque_ratio[1][0]`).
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
import time as clock
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dct_cosim.figures import figure_png
from dct_cosim.files import read_toml_file, write_atomic
from dct_cosim.folders import output_lock
from dct_cosim.inputs.scenario import ScenarioError, load_scenario
from dct_cosim.studies.executors import METRICS, Executor, SweepError, load_rating
from dct_cosim.studies.targets import Target, load_target

if TYPE_CHECKING:
    from dct_cosim.analysis.rating import RatingModel

SWEEP_KEYS = {  # the keys of a sweep file, declared once: the loader checks against them, the docs list them
    "base": "the scenario file the runs vary, relative to the sweep file (required)",
    "design": "grid (every combination), list (the i-th value of each) or random (a Latin hypercube); default grid",
    "parameters": "a table of dotted paths into the scenario, vehicle or calibration file: { values = [...] } "
                  "(grid, list) or { min, max } (random)",
    "runs": "random designs: how many runs",
    "seed": "random designs: the seed (default 0)",
    "target": "a measured log the runs are fitted to (the [target] table below): every run gets a fit_error",
    "rating": "a rating model file, relative to the sweep file: each run's driveability events are graded "
              "(the worst_grade column; docs/driveability.md)",
}


@dataclass
class Sweep:
    """A validated sweep: the base scenario and every run's parameter values."""

    path: Path
    base: Path
    names: list[str]
    runs: list[dict[str, float]]
    target: Target | None = None
    rating: RatingModel | None = None  # grades each run's driveability events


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
            if not (isinstance(low, (int, float)) and isinstance(high, (int, float))) \
                    or isinstance(low, bool) or isinstance(high, bool) or not low < high:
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
    data = read_toml_file(path, SweepError)
    unknown = sorted(set(data) - set(SWEEP_KEYS))
    if unknown:
        raise SweepError(f"{path}: unknown key '{unknown[0]}' (expected {', '.join(SWEEP_KEYS)})")
    base = data.get("base")
    if not isinstance(base, str):
        raise SweepError(f"{path}: key 'base': expected the path of the base scenario, found {base!r}")
    base_path = (path.parent / base).resolve()
    if not base_path.is_file():
        raise SweepError(f"{path}: key 'base': expected an existing scenario file, found '{base}' "
                         f"({base_path} {'is a folder' if base_path.is_dir() else 'does not exist'})")
    names, runs = _design(path, data)
    for index, values in enumerate(runs):
        try:
            load_scenario(base_path, values)
        except ScenarioError as error:
            raise SweepError(f"{path}: run {index} ({values}) is not a valid scenario: {error}") from error
    target = load_target(data["target"], path, SweepError) if "target" in data else None
    return Sweep(path, base_path, names, runs, target, load_rating(path, data))


# -- one run, in whichever process executes it ----------------------------------------------------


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


def design_identity(sweep: Sweep) -> str:
    """A hash of the sweep file, its base scenario and every run's values."""
    digest = hashlib.sha256()
    digest.update(sweep.path.read_bytes())
    digest.update(sweep.base.read_bytes())
    digest.update(json.dumps([sweep.names, sweep.runs], sort_keys=True).encode())
    return digest.hexdigest()


def _kept_rows(sweep: Sweep, path: Path, columns: list[str]) -> list[dict[str, str]]:
    """The rows of a table that are finished runs of this design, each once; other lines
    (half-written, foreign, duplicated or failed runs) are dropped, so their runs are redone."""
    text = path.read_text()
    if text and not text.endswith("\n"):  # a sweep killed in the middle of a line
        text = text[: text.rfind("\n") + 1]
    lines = text.splitlines()
    if not lines:
        return []
    if next(csv.reader([lines[0]])) != columns:
        raise SweepError(f"{path}: its columns are not this sweep's ({lines[0]!r})")
    kept: dict[int, dict[str, str]] = {}
    for row in csv.DictReader(io.StringIO("\n".join(lines) + "\n")):
        index = row.get("run") or ""
        if (None in row or any(row.get(c) is None for c in columns) or not index.isdigit()
                or int(index) >= len(sweep.runs) or int(index) in kept or row["status"] != "ok"
                or any(row[name] != repr(float(sweep.runs[int(index)][name])) for name in sweep.names)):
            continue
        kept[int(index)] = row
    return [kept[i] for i in sorted(kept)]


def _prepare_table(sweep: Sweep, out: Path, columns: list[str], resume: bool) -> set[int]:
    """Create the table, or on resume keep its good rows (rewritten atomically) and return the
    runs done. A table of another design is refused; one with no finished run is replaced."""
    table, identity_path = out / "sweep.csv", out / "sweep.design.json"
    identity = design_identity(sweep)
    if table.exists():
        if not resume:
            if read_table(table):
                raise SweepError(f"{table} exists: use --resume to continue that sweep, or another --out")
        else:
            recorded = json.loads(identity_path.read_text()).get("identity") if identity_path.is_file() else None
            if recorded != identity:
                raise SweepError(f"{table}: made by another sweep design (the sweep file, its base scenario or "
                                 "its runs changed); use another --out")
            kept = _kept_rows(sweep, table, columns)
            write_atomic(table, (",".join(columns) + "\n" + "".join(_line(columns, row) for row in kept)).encode())
            return {int(row["run"]) for row in kept}
    record = {"identity": identity, "sweep": str(sweep.path), "runs": len(sweep.runs)}
    write_atomic(identity_path, (json.dumps(record, indent=2) + "\n").encode())
    write_atomic(table, (",".join(columns) + "\n").encode())
    return set()


def run_sweep(sweep: Sweep, out_dir: Path | str, workers: int | None = None, scheduler: Any = None,
              resume: bool = False, progress: bool | None = None) -> Path:
    """Run every run not yet in out_dir/sweep.csv; rows are appended as runs finish. The table
    is held for this process while it runs (a second sweep into it is refused, naming this one)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "sweep.csv"
    columns = _columns(sweep)
    show = sys.stderr.isatty() if progress is None else progress
    # a scheduler that is not one fails in the executor's start, before the table
    with output_lock(table), Executor(workers, scheduler) as executor:
        done = _prepare_table(sweep, out, columns, resume)
        pending = [(i, values) for i, values in enumerate(sweep.runs) if i not in done]
        started, finished, failures = clock.perf_counter(), 0, 0
        with table.open("a") as handle:
            for index, row in executor.imap_unordered(str(sweep.base), pending, sweep.target, sweep.rating):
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
    metrics = ["shift_duration_s", "shift_peak_jerk_mps3", "shift_vdv", "clutch_energy_J", "engine_flare_rpm",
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

    trade = np.array([[float(r["shift_duration_s"]), float(r["shift_peak_jerk_mps3"]), float(r["clutch_energy_J"])]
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


