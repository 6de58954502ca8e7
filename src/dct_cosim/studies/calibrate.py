"""Calibration by optimisation: tune chosen calibration values of a scenario for a weighted
objective under limits, with SciPy's differential evolution, its evaluations run in
parallel through the sweep executor (local processes or Dask).

A calibration file (TOML):

    base = "../upshift_1_2_short.toml"      # scenario whose calibration is tuned
    output = "focus_tuned.toml"            # name of the new calibration file, written into --out
    seed = 1
    max_generations = 6
    population = 5                         # members per tuned value
    [parameters]                           # calibration paths, bounds
    "power_on_upshift.off_going_torque_ratio[2][0]" = { min = 0.2, max = 0.8 }
    "power_on_upshift.inertia_phase_design_s" = { min = 0.35, max = 1.0 }
    [objective]                            # weights of the metrics (all minimised)
    shift_duration_s = 1.0
    shift_peak_jerk_mps3 = 0.02
    clutch_energy_J = 0.0001
    engine_flare_rpm = 0.002
    [limits]
    min_torque_phase_output_ratio = 0.2    # no tie-up
    min_engine_speed_rpm = 600             # no stall
    min_shift_duration_s = 0.8             # the paper's shift window
    max_shift_duration_s = 1.3
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dct_cosim.files import dump_toml, finite_json, read_toml_file, set_path, split_path, write_atomic
from dct_cosim.inputs.scenario import ScenarioError, load_scenario
from dct_cosim.studies.executors import Executor, SweepError, load_rating
from dct_cosim.studies.targets import Target, load_target

if TYPE_CHECKING:
    from dct_cosim.analysis.rating import RatingModel

PENALTY = 100.0


@dataclass
class CalibrationProblem:
    path: Path
    base: Path
    output: str             # file name of the tuned calibration inside the output folder
    names: list[str]
    bounds: list[tuple[float, float]]
    weights: dict[str, float]
    limits: dict[str, float]
    seed: int
    max_generations: int
    population: int
    target: Target | None = None  # a measured log to fit (objective key fit_error)
    rating: RatingModel | None = None  # grades the driveability events (objective key worst_grade)


PROBLEM_KEYS = {  # the keys of a calibration problem file, declared once (the loader and the docs read them)
    "base": "the scenario whose calibration is tuned, relative to the problem file (required)",
    "output": "the file name of the tuned calibration, written into --out (.toml, no folder; required)",
    "parameters": "a table of calibration paths to tune, each { min, max } (required)",
    "objective": "a table of weights by metric (the sweep table's columns, fit_error with a target)",
    "limits": "a table of constraints a candidate must meet (the LIMITS below)",
    "seed": "the optimiser's seed (default 0)",
    "max_generations": "generations of the differential evolution (default 6)",
    "population": "its population per parameter (default 5)",
    "target": "a measured log the runs are fitted to (the [target] table)",
    "rating": "a rating model file that grades each run's driveability events (objective worst_grade, weighted "
              "below 0 to maximise it)",
}
LIMITS = {  # the constraints a problem's [limits] may set
    "min_torque_phase_output_ratio": "the output torque may fall no lower in the torque phase, as a share of before",
    "min_engine_speed_rpm": "the engine may fall no lower (rpm)",
    "max_shift_duration_s": "a shift may take no longer (s)",
    "min_shift_duration_s": "a shift may take no less (s)",
}


def load_problem(path: Path | str) -> CalibrationProblem:
    path = Path(path).resolve()
    data = read_toml_file(path, SweepError)
    unknown = sorted(set(data) - set(PROBLEM_KEYS))
    if unknown:
        raise SweepError(f"{path}: unknown key '{unknown[0]}' (expected one of {', '.join(sorted(PROBLEM_KEYS))})")
    base = data.get("base")
    if not isinstance(base, str) or not (path.parent / base).is_file():
        where = (path.parent / base).resolve() if isinstance(base, str) else None
        why = "" if where is None else f" ({where} {'is a folder' if where.is_dir() else 'does not exist'})"
        raise SweepError(f"{path}: key 'base': expected an existing scenario file, found {base!r}{why}")
    base_path = (path.parent / base).resolve()
    load_scenario(base_path)  # the base must be a valid scenario before anything runs
    output = data.get("output")
    if not isinstance(output, str) or not output.endswith(".toml") or Path(output).name != output:
        raise SweepError(f"{path}: key 'output': expected a file name for the new calibration (.toml, no folder: "
                         f"it is written into --out), found {output!r}")
    parameters = data.get("parameters") or {}
    if not parameters:
        raise SweepError(f"{path}: key 'parameters': expected calibration values to tune")
    names, bounds = [], []
    for name, spec in parameters.items():
        low, high = (spec or {}).get("min"), (spec or {}).get("max")
        if not (isinstance(low, (int, float)) and isinstance(high, (int, float))) or not low < high:
            raise SweepError(f"{path}: key 'parameters.{name}': expected numbers min < max, found {spec!r}")
        try:
            load_scenario(base_path, {f"calibration.{name}": float(low)})
            load_scenario(base_path, {f"calibration.{name}": float(high)})
        except ScenarioError as error:
            raise SweepError(f"{path}: key 'parameters.{name}': {error}") from error
        names.append(name)
        bounds.append((float(low), float(high)))
    weights = data.get("objective") or {}
    from dct_cosim.studies.executors import METRICS

    for metric, weight in weights.items():
        if metric not in METRICS or not isinstance(weight, (int, float)):
            raise SweepError(f"{path}: key 'objective.{metric}': expected a weight for one of {METRICS}")
    limits = data.get("limits") or {}
    for limit in limits:
        if limit not in LIMITS:
            raise SweepError(f"{path}: key 'limits.{limit}': unknown limit")
    target = load_target(data["target"], path, SweepError) if "target" in data else None
    if "fit_error" in weights and target is None:
        raise SweepError(f"{path}: key 'objective.fit_error': needs a [target] measured log to fit")
    rating = load_rating(path, data)
    if "worst_grade" in weights and rating is None:
        raise SweepError(f"{path}: key 'objective.worst_grade': needs a rating model file (key 'rating')")
    return CalibrationProblem(path, base_path, output, names, bounds, {k: float(v) for k, v in weights.items()},
                              {k: float(v) for k, v in limits.items()}, int(data.get("seed", 0)),
                              int(data.get("max_generations", 6)), int(data.get("population", 5)), target, rating)


def objective(problem: CalibrationProblem, row: dict[str, Any]) -> float:
    """Weighted metrics plus a penalty for each limit broken (or a failed run)."""
    if row["status"] != "ok" or row.get("completed", 0.0) != 1.0:
        return PENALTY * 10
    value = sum(weight * row[metric] for metric, weight in problem.weights.items())
    limits = problem.limits
    ratio = row["torque_phase_min_output_torque_ratio"]
    if "min_torque_phase_output_ratio" in limits and math.isfinite(ratio):
        value += PENALTY * max(0.0, limits["min_torque_phase_output_ratio"] - ratio)
    if "min_engine_speed_rpm" in limits:
        value += PENALTY * max(0.0, limits["min_engine_speed_rpm"] - row["min_engine_speed_rpm"]) / 100
    if "max_shift_duration_s" in limits:
        value += PENALTY * max(0.0, row["shift_duration_s"] - limits["max_shift_duration_s"])
    if "min_shift_duration_s" in limits:
        value += PENALTY * max(0.0, limits["min_shift_duration_s"] - row["shift_duration_s"])
    return float(value) if math.isfinite(value) else PENALTY * 10


def _overrides(problem: CalibrationProblem, x: np.ndarray) -> dict[str, float]:
    return {f"calibration.{name}": float(v) for name, v in zip(problem.names, x, strict=True)}


class CalibrationFailed(SweepError):
    """No evaluation of the calibration problem gave a usable run."""


def output_paths(problem: CalibrationProblem, out_dir: Path | str, force: bool = False) -> tuple[Path, Path]:
    """The tuned calibration and its report inside out_dir; never an input, never an earlier
    result unless forced."""
    scenario = load_scenario(problem.base)
    target = (Path(out_dir) / problem.output).resolve()
    report = target.with_suffix(".report.json")
    inputs = {problem.path, problem.base, scenario.calibration_path, scenario.vehicle.path}
    if target in inputs or report in inputs:
        raise SweepError(f"--out {out_dir}: {target} is an input of the calibration problem; choose another folder")
    if not force and (target.exists() or report.exists()):
        raise SweepError(f"{target} exists (an earlier calibration): use another --out, or --force to replace it")
    return target, report


def calibrate(problem: CalibrationProblem, out_dir: Path | str, workers: int | None = None, scheduler: Any = None,
              force: bool = False) -> dict:
    """Optimise; write the new calibration and a report into out_dir; return the report."""
    from scipy.optimize import differential_evolution

    target, report_path = output_paths(problem, out_dir, force)
    scenario = load_scenario(problem.base)
    calibration = tomllib.loads(scenario.calibration_path.read_text())
    start = []
    for name in problem.names:
        node: Any = calibration
        for part in split_path(name):
            node = node[part]
        start.append(float(node))
    history: list[dict] = []
    with Executor(workers, scheduler) as executor:
        def evaluate_many(function, population):
            members = [np.asarray(x, dtype=float) for x in population]
            rows = executor.map(str(problem.base), [_overrides(problem, x) for x in members], problem.target,
                                problem.rating)
            values = [objective(problem, row) for row in rows]
            history.extend({"x": x.tolist(), "objective": v} for x, v in zip(members, values, strict=True))
            return values

        before_row = executor.map(str(problem.base), [_overrides(problem, np.array(start))], problem.target,
                                  problem.rating)[0]
        low, high = np.array(problem.bounds).T
        margin = 1e-9 * (high - low)
        x0 = np.clip(start, low + margin, high - margin)  # a start outside the bounds enters at the edge
        result = differential_evolution(lambda x: 0.0, problem.bounds, x0=x0, seed=problem.seed,
                                        maxiter=problem.max_generations, popsize=problem.population,
                                        polish=False, updating="deferred", workers=evaluate_many, tol=1e-6)
        best = min(history, key=lambda h: h["objective"])
        if best["objective"] >= PENALTY * 10:
            raise CalibrationFailed(f"{problem.path}: none of {len(history)} runs gave a usable shift "
                                    f"(first error: {before_row.get('error') or 'shift not completed'}); "
                                    "nothing written")
        after_row = executor.map(str(problem.base), [_overrides(problem, np.array(best["x"]))], problem.target,
                                 problem.rating)[0]

    for name, v in zip(problem.names, best["x"], strict=True):
        set_path(calibration, name, float(v), scenario.calibration_path)
    header = (f"# Generated by `dct-cosim calibrate {problem.path.name}` from {scenario.calibration_path.name}\n"
              f"# objective {objective(problem, before_row):.4f} -> {objective(problem, after_row):.4f}\n")
    write_atomic(target, (header + dump_toml(calibration)).encode())
    report = {
        "calibration_written": str(target),
        "parameters": problem.names,
        "before": {"values": start, "objective": objective(problem, before_row), "metrics": before_row},
        "after": {"values": best["x"], "objective": objective(problem, after_row), "metrics": after_row},
        "evaluations": len(history) + 2,
        "generations": int(result.nit),
    }
    write_atomic(report_path, (json.dumps(finite_json(report), indent=2, default=float) + "\n").encode())
    return report
