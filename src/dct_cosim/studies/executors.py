"""Where the runs of a sweep or a calibration are done: one process, a pool of local worker
processes, or a Dask cluster by its scheduler's address (`Executor`); each run is `evaluate`:
the base scenario with a point's values, run, and its metrics flattened into a table row.
A worker process keeps one plant FMU instance for all its runs (`worker_plant`)."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.plants.build import DEFAULT_MODEL
from dct_cosim.studies.targets import Target, fit_error

if TYPE_CHECKING:
    from dct_cosim.analysis.rating import RatingModel

METRICS = ["completed", "shift_duration_s", "torque_phase_s", "inertia_phase_s", "shift_peak_jerk_mps3", "shift_vdv",
           "peak_jerk_mps3", "vdv", "max_tie_up_Nm", "fuel_l_per_100km", "cycle_shifts", "cycle_outside_share",
           "clutch_energy_J", "clutch1_energy_J", "clutch2_energy_J", "engine_flare_rpm", "min_engine_speed_rpm",
           "max_output_torque_Nm", "min_output_torque_Nm", "torque_phase_min_output_torque_ratio", "lock_time_s",
           "fit_error", "worst_grade", "event_peak_jerk_mps3", "worst_torque_hole_mps2", "wall_s"]


class SweepError(ValueError):
    """A sweep file is malformed."""


_PLANTS: dict[str, Any] = {}  # one FMU instance per Modelica class (or FMU file) per worker process, reused


def worker_plant(model: str = DEFAULT_MODEL, fmu_path: str | None = None):
    """This process's plant of the Modelica class `model`, or of the FMU file at `fmu_path` (one
    instance each, made once)."""
    key = fmu_path or model
    if key not in _PLANTS:
        from dct_cosim.cosim.master import make_plant

        _PLANTS[key] = make_plant(fmu_path, model=model)
    return _PLANTS[key]


def close_worker_plant() -> None:
    """Free this process's FMU instances and remove their extracted copies."""
    while _PLANTS:
        _PLANTS.popitem()[1].close()


def worker_start() -> None:
    """In each local worker: die with the parent (Linux), and clean up on the way out."""
    import ctypes
    import multiprocessing.util
    import signal

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass

    def terminate(signum, frame):
        close_worker_plant()
        os._exit(128 + signum)

    signal.signal(signal.SIGTERM, terminate)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    multiprocessing.util.Finalize(None, close_worker_plant, exitpriority=10)


def flatten_metrics(metrics: dict) -> dict[str, float]:
    """The sweep's metric columns from a run's metrics.json content."""
    shift = metrics["shifts"][0] if metrics["shifts"] else {}
    row = {name: metrics.get(name) for name in METRICS}
    row["completed"] = float(all(s["completed"] for s in metrics["shifts"])) if metrics["shifts"] else float("nan")
    row["shift_duration_s"] = shift.get("duration_s")
    row["torque_phase_s"] = shift.get("torque_phase_s")
    row["inertia_phase_s"] = shift.get("inertia_phase_s")
    row["torque_phase_min_output_torque_ratio"] = shift.get("torque_phase_min_output_torque_ratio")
    row["shift_vdv"] = shift.get("vdv")
    cycle = metrics.get("cycle", {})  # a drive cycle: what a shift-schedule study weighs
    row["fuel_l_per_100km"] = cycle.get("fuel_l_per_100km")
    row["cycle_shifts"] = cycle.get("shifts")
    row["cycle_outside_share"] = cycle.get("outside_tolerance_share")
    row["clutch_energy_J"] = metrics["clutch1_energy_J"] + metrics["clutch2_energy_J"]
    # driveability: the worst event's grade (a rating model given), the events' worst peak jerk and
    # upshift torque hole where the driver did not brake
    events = metrics.get("driveability", {}).get("events", [])
    grades = [e["grade"] for e in events if e["grade"] is not None]
    unbraked = [e["features"] for e in events if not e.get("braking")]
    row["worst_grade"] = min(grades) if grades else None
    row["event_peak_jerk_mps3"] = max((f["peak_jerk_mps3"] for f in unbraked), default=None)
    row["worst_torque_hole_mps2"] = max((f["torque_hole_mps2"] for f in unbraked if "torque_hole_mps2" in f),
                                        default=None)
    return {k: (float("nan") if v is None else float(v)) for k, v in row.items()}


def evaluate(base: str, values: dict[str, float], target: Target | None = None,
             rating: RatingModel | None = None) -> dict[str, Any]:
    """Run the base scenario with `values` (its driveability events graded by `rating`, if given);
    never raises: a failure is a row with its error."""
    from dct_cosim.analysis.metrics import compute_metrics
    from dct_cosim.analysis.rating import NO_RATING
    from dct_cosim.cosim.master import run

    try:
        scenario = load_scenario(base, values)
        result = run(scenario, plant=worker_plant(scenario.vehicle.gearbox.model), progress=False)
        metrics = compute_metrics(result, rating or NO_RATING)
        row = {"status": result.status, "error": result.error or "", **flatten_metrics(metrics)}
        if target is not None and result.status == "ok":
            row["fit_error"] = fit_error(result, target)
        return row
    except Exception as error:  # a failed run is recorded, the sweep goes on
        return failed_row(f"{type(error).__name__}: {error}")


def load_rating(path: Path, data: dict) -> RatingModel | None:
    """The rating model a sweep or calibration problem file names (`rating`), or None."""
    from dct_cosim.analysis.rating import load_rating_model
    from dct_cosim.files import ScenarioError

    if "rating" not in data:
        return None
    name = data["rating"]
    if not isinstance(name, str) or not (path.parent / name).is_file():
        raise SweepError(f"{path}: key 'rating': expected an existing rating model file, found {name!r}")
    try:
        return load_rating_model(path.parent / name)
    except ScenarioError as error:
        raise SweepError(f"{path}: key 'rating': {error}") from error


def failed_row(error: str) -> dict[str, Any]:
    """A table row for a run that gave no metrics, with why."""
    return {"status": "failed", "error": error, **{m: float("nan") for m in METRICS}}


def _outcome(future: Any, lost: Callable[[str], Any]) -> Any:
    """A finished future's value; a call its worker never returned (the worker process died, the
    cluster lost it more often than the scheduler retries) is lost(why)."""
    try:
        return future.result()
    except Exception as error:
        return lost(f"lost: its worker died ({type(error).__name__}: {str(error)[:200]})")


# -- executors ---------------------------------------------------------------------------------------


SCHEDULER_TIMEOUT_S = 10.0


def connect(address: str):
    """A Dask client for a scheduler address, or one SweepError within the timeout: nothing
    listening, not a Dask scheduler (a web server, a banner), or an address that is not one."""
    import queue
    import threading

    from dask.distributed import Client

    answer: queue.Queue = queue.Queue()

    def attempt():
        try:
            answer.put(Client(address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False))
        except BaseException as error:  # whatever a foreign peer makes the client raise
            answer.put(error)

    # the handshake with a peer that never answers like a scheduler can outlive the client's own
    # timeout: bound the whole attempt, in a daemon thread that cannot hold up the exit
    threading.Thread(target=attempt, daemon=True, name="dask-connect").start()
    limit = SCHEDULER_TIMEOUT_S + 5.0
    try:
        result = answer.get(timeout=limit)
    except queue.Empty:
        raise SweepError(f"--scheduler {address}: no Dask scheduler answered within {limit:.0f} s "
                         "(is it the scheduler's port, not the dashboard's?)") from None
    if isinstance(result, BaseException):
        raise SweepError(f"--scheduler {address}: not a reachable Dask scheduler ({type(result).__name__}: "
                         f"{str(result)[:200]})") from result
    return result


class Executor:
    """Runs `evaluate` calls on a local process pool or a Dask cluster; yields (key, row) as they finish."""

    def __init__(self, workers: int | None = None, scheduler: str | Any | None = None) -> None:
        self.scheduler = scheduler
        self.workers = workers or 1
        self._pool: Any = None    # a ProcessPoolExecutor while in use
        self._client: Any = None  # a Dask client while in use

    def __enter__(self) -> Executor:
        if self.scheduler is not None:
            self._client = self.scheduler if hasattr(self.scheduler, "submit") else connect(self.scheduler)
        elif self.workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("fork"),
                                             initializer=worker_start)
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._client is not None:
            with contextlib.suppress(Exception):  # a worker already gone has nothing left to free
                self._client.run(close_worker_plant)  # the workers free their FMU copies
        if self._client is not None and self._client is not self.scheduler:
            self._client.close()
        if self._pool is None and self._client is None:
            close_worker_plant()  # the runs ran in this process

    def imap_unordered(self, base: str, jobs: Iterable[tuple[Any, dict]], target: Target | None = None,
                       rating: RatingModel | None = None) -> Iterable[tuple[Any, dict]]:
        """(key, row) of each `evaluate` of the base scenario with a job's values, as they finish."""
        return self.each(evaluate, ((key, (base, values, target, rating)) for key, values in jobs), failed_row)

    def each(self, function: Callable[..., Any], jobs: Iterable[tuple[Any, tuple]],
             lost: Callable[[str], Any]) -> Iterable[tuple[Any, Any]]:
        """(key, function(*arguments)) of each job, as they finish; a call its worker never returned
        gives lost(why) instead."""
        jobs = list(jobs)
        if self._client is not None:
            from dask.distributed import as_completed as dask_completed

            futures = {self._client.submit(function, *arguments, pure=False): key for key, arguments in jobs}
            # the client is not the default one (connect): the collector is told its loop
            for future in dask_completed(futures, loop=self._client.loop):
                yield futures[future], _outcome(future, lost)
        elif self._pool is not None:
            from concurrent.futures import as_completed

            futures = {self._pool.submit(function, *arguments): key for key, arguments in jobs}
            for future in as_completed(futures):
                yield futures[future], _outcome(future, lost)
        else:
            for key, arguments in jobs:
                yield key, function(*arguments)

    def map(self, base: str, values: list[dict], target: Target | None = None,
            rating: RatingModel | None = None) -> list[dict]:
        """Rows in the order of `values` (for optimisers)."""
        rows: dict[int, dict] = dict(self.imap_unordered(base, enumerate(values), target, rating))
        return [rows[i] for i in range(len(values))]


# -- the table -------------------------------------------------------------------------------------
