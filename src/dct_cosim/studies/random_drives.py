"""Random drives: seeded scenarios of what a driver does between scripts (pedal moves of any size
and speed, braking to a stop or not, tip-ins in shifts, grades, loads, a trailer, reverse), and
the criteria a production TCU is held to on any of them.

A drive is a scenario document (the same TOML a user writes), so a drive that fails is kept as a
regression scenario by writing it out (`write_drive`). `random_drive(seed)` draws one; the
hypothesis strategies of the tests draw the same kind of document and shrink a failure to the
smallest drive that shows it.
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dct_cosim.files import dump_toml, write_atomic
from dct_cosim.resources import SCENARIO_DIR

# what every drive is held to (the manoeuvre battery's criteria, scenarios/battery)
SHIFT_TIME_S = 1.2          # every shift completes within this
MIN_ENGINE_RPM = 650.0      # the engine never falls below this
SHIFT_JERK = 15.0           # m/s3, peak jerk inside every shift window (beyond what the driver's brake makes)
TIE_UP_NM = 20.0            # N.m the off-going clutch may carry against the on-coming one
ENERGY = 1e-4               # the energy account closes to this share of the throughput
LIMIT_RPM = 6800.0 + 30.0   # the rev limiter's full cut, plus its hysteresis band
BRAKE_RATE = 2000.0         # N.m/s: a driver's brake moving faster than this makes its own jerk

DEFAULT_VEHICLE = SCENARIO_DIR / "vehicles" / "focus.toml"  # the car drives run on unless told
DEFAULT_CALIBRATION = SCENARIO_DIR / "calibration" / "focus.toml"


@dataclass(frozen=True)
class DriveRanges:
    """What a random drive is drawn from."""

    duration_s: float = 25.0
    pedal_moves: tuple[int, int] = (6, 9)          # pedal moves per drive
    move_s: tuple[float, float] = (0.15, 0.6)      # how long a pedal move takes
    brake_Nm: tuple[float, float] = (400.0, 2500.0)
    brake_share: float = 0.35                      # share of pedal moves that are a braking phase instead
    grade: tuple[float, float] = (-0.06, 0.12)
    extra_mass_kg: tuple[float, float] = (0.0, 800.0)
    moving_start_share: float = 0.3                # share of drives that start moving in gear
    reverse_share: float = 0.05                    # share of drives that are a parking manoeuvre in reverse
    engine_temperature_C: tuple[float, float] = (-20.0, 90.0)  # the engine at the start: cold to warm


@dataclass(frozen=True)
class Move:
    """One thing the driver does: a pedal move, or a braking phase (the pedal released first)."""

    time_s: float
    length_s: float      # how long the move takes
    brake: bool          # a braking phase (level in N.m) or a pedal move (level 0..1)
    level: float


@dataclass(frozen=True)
class Drive:
    """A drive: the driver's moves, the road and the load, and how it starts."""

    moves: tuple[Move, ...]
    grade: float = 0.0
    extra_mass_kg: float = 0.0
    start_gear: int = 1          # -1: a parking manoeuvre in reverse
    start_speed_kmh: float = 0.0
    duration_s: float = 25.0
    engine_temperature_C: float | None = None  # the engine's start temperature (None: warm, the model's)


def _pairs(points: list[tuple[float, float]]) -> list[list[float]]:
    return [[round(t, 3), round(v, 3)] for t, v in points]


def drive_document(drive: Drive, name: str, vehicle: str = "", calibration: str = "") -> dict:
    """The scenario document of `drive`: the pedal and brake tables its moves make (a move waits
    for the one before; a braking phase lifts the pedal first, a pedal move releases the brake
    first). `vehicle` and `calibration` are the paths written into it (default: the bundled
    Focus files, absolute)."""
    tables: dict[bool, list[tuple[float, float]]] = {False: [(0.0, 0.0)], True: [(0.0, 0.0)]}  # pedal, brake
    levels = {False: 0.0, True: 0.0}
    for move in sorted(drive.moves, key=lambda m: m.time_s):
        t = max(move.time_s, tables[False][-1][0] + 0.01, tables[True][-1][0] + 0.01)
        other = not move.brake
        if levels[other] > 0.0:  # the other pedal comes off first
            tables[other] += [(t, levels[other]), (t + move.length_s, 0.0)]
            t += move.length_s
            levels[other] = 0.0
        tables[move.brake] += [(t, levels[move.brake]), (t + move.length_s, move.level)]
        levels[move.brake] = move.level
    throttle, brake = tables[False], tables[True]
    document: dict = {
        "name": name,
        "description": f"Random drive: {len(drive.moves)} moves, grade {drive.grade * 100:.1f} %, "
                       f"{drive.extra_mass_kg:.0f} kg extra"
                       + ("" if drive.engine_temperature_C is None
                          else f", engine at {drive.engine_temperature_C:.0f} degC"),
        "vehicle": vehicle or str(DEFAULT_VEHICLE),
        "calibration": calibration or str(DEFAULT_CALIBRATION),
        "duration_s": drive.duration_s,
        "driver": {"throttle": _pairs(throttle), "brake": _pairs(brake)},
        "road": {"grade": [[0.0, round(drive.grade, 3)]], "extra_mass_kg": round(drive.extra_mass_kg, 1)},
    }
    if drive.start_gear != 1 or drive.start_speed_kmh > 0.0:
        document["start"] = {"gear": drive.start_gear}
        if drive.start_speed_kmh > 0.0:
            document["start"]["vehicle_speed_kmh"] = round(drive.start_speed_kmh, 1)
    if drive.engine_temperature_C is not None:
        document.setdefault("start", {})["engine_temperature_C"] = round(drive.engine_temperature_C, 1)
    return document


START_SPEEDS_KMH = {2: (15, 40), 3: (25, 60), 4: (35, 80), 5: (45, 100), 6: (55, 120)}  # a moving start


def draw_drive(seed: int, ranges: DriveRanges = DriveRanges()) -> Drive:
    """Random drive `seed`: pedal moves of random size and speed at random times, braking phases,
    a grade, an extra mass, a start at rest, moving in gear or in reverse, and an engine cold or
    warm at the start (drawn apart, so a seed's driver is the same whatever the engine's range)."""
    rng = random.Random(seed)
    duration = ranges.duration_s
    reverse = rng.random() < ranges.reverse_share
    count = rng.randint(*ranges.pedal_moves)
    times = sorted(rng.uniform(0.3, duration - 0.8) for _ in range(count))
    moves = []
    for t in times:
        length = rng.uniform(*ranges.move_s)
        if rng.random() < ranges.brake_share:
            moves.append(Move(t, length, True, rng.uniform(*ranges.brake_Nm)))
        else:
            level = rng.choice((0.0, rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0), 1.0)) if not reverse \
                else rng.uniform(0.0, 0.35)
            moves.append(Move(t, length, False, level))
    grade = rng.uniform(*ranges.grade)
    gear, speed = (-1, 0.0) if reverse else (1, 0.0)
    if not reverse and rng.random() < ranges.moving_start_share:
        gear = rng.randint(2, 6)
        speed = rng.uniform(*START_SPEEDS_KMH[gear])
    engine_temperature = random.Random(f"engine start {seed}").uniform(*ranges.engine_temperature_C)
    return Drive(tuple(moves), grade, rng.uniform(*ranges.extra_mass_kg), gear, speed, duration, engine_temperature)


def random_drive(seed: int, ranges: DriveRanges = DriveRanges(), vehicle: str = "", calibration: str = "") -> dict:
    """The scenario document of random drive `seed` (draw_drive)."""
    return drive_document(draw_drive(seed, ranges), f"random_drive_{seed}", vehicle, calibration)


def write_drive(document: dict, path: Path | str) -> Path:
    """Write a drive's scenario document as a TOML scenario file (atomically)."""
    path = Path(path)
    write_atomic(path, dump_toml(document).encode())
    return path


def brake_moving(result, window) -> bool:
    """Did the driver's brake move faster than BRAKE_RATE inside `window` (a mask of samples)?"""
    brake = result.signal("brake_torque")[window]
    if len(brake) < 2:
        return False
    return bool(np.max(np.abs(np.diff(brake))) / result.sample_s > BRAKE_RATE)


def violations(result, metrics: dict) -> list[str]:
    """What a run did that a production TCU must not: its status, a shift too slow, too jerky or
    tied up, the engine out of its range, the energy account open. Empty for a good run."""
    found = []
    if result.status != "ok":
        found.append(f"status {result.status}: {result.error}")
    time = result.time
    for shift in metrics["shifts"]:
        name = f"{shift['from_gear']}-{shift['to_gear']} at {shift['start_s']:.2f} s"
        if shift["outcome"] == "completed" and shift["duration_s"] > SHIFT_TIME_S:
            found.append(f"shift time: {name} took {shift['duration_s']:.2f} s")
        end = shift["end_s"] if shift["end_s"] is not None else time[-1]
        window = (time >= shift["start_s"]) & (time <= end + 0.15)
        if shift.get("peak_jerk_mps3", 0.0) > SHIFT_JERK and not brake_moving(result, window):
            found.append(f"shift jerk: {name} {shift['peak_jerk_mps3']:.1f} m/s3")
        if shift.get("tie_up_Nm", 0.0) > TIE_UP_NM:
            found.append(f"tie-up: {name} {shift['tie_up_Nm']:.1f} N.m")
    if metrics["min_engine_speed_rpm"] < MIN_ENGINE_RPM:
        found.append(f"engine speed: {metrics['min_engine_speed_rpm']:.0f} rpm")
    if metrics["max_engine_speed_rpm"] > LIMIT_RPM:
        found.append(f"engine over-rev: {metrics['max_engine_speed_rpm']:.0f} rpm")
    if abs(metrics["energy_J"]["imbalance_ratio"]) > ENERGY:
        found.append(f"energy account: {metrics['energy_J']['imbalance_ratio']:.1e}")
    if not np.all(np.isfinite(result.outputs)):
        found.append("non-finite outputs")
    return found + recorded_violations(result)


def recorded_violations(result) -> list[str]:
    """What the recorded time series shows of the monitor's invariants, found independently of it
    (a run that says ok with one of these is the worst kind of wrong run): a clutch slipping to
    drive the car off in a gear above 2nd outside shifts, a facing past the calibration's
    temperature limit."""
    cal = result.scenario.calibration
    found = []
    time = result.time
    for clutch, shaft, gear_input in (("clutch1", "solid_shaft_speed", "gear_odd"),
                                      ("clutch2", "hollow_shaft_speed", "gear_even")):
        gear = result.signal(gear_input)
        slip = result.signal(f"{clutch}_slip_speed") * np.where(gear < 0, -1.0, 1.0)
        driving_off = ((result.signal(f"{clutch}_capacity") >= 5.0) & (slip > cal.clutch.slip_detect)
                       & (np.abs(result.signal(shaft)) < cal.drive_off.anti_stall_speed) & (np.abs(gear) > 2))
        for shift in result.shifts:  # an off-going clutch slips by design
            end = shift["end_s"] if shift["end_s"] is not None else np.inf
            driving_off &= ~((time >= shift["start_s"]) & (time <= end))
        if result.scenario.start_speed_kmh <= 0.0 and abs(result.scenario.start_gear) > 2:
            driving_off[:] = False  # the scenario asks for that launch
        if np.any(driving_off):
            k = int(np.argmax(driving_off))
            found.append(f"launch gear: recorded at t={time[k]:.3f} s: {clutch} slips to drive off in gear "
                         f"{int(gear[k])}")
        hottest = float(np.max(result.signal(f"{clutch}_temperature")))
        if hottest > cal.limits.facing_temperature:
            found.append(f"clutch heat: recorded {clutch} facing at {hottest - 273.15:.0f} degC")
    return found


@dataclass
class DriveOutcome:
    """How one random drive went: what it broke (nothing for a good drive)."""

    seed: int
    status: str
    violations: list[str]
    document: dict
    worst_event: dict | None = None  # the drive's worst driveability event (worst_event)

    @property
    def causes(self) -> set[str]:
        """The classes of what it broke: the invariant or criterion before each message's colon."""
        return {re.split(r":| at t=", v.removeprefix(f"status {self.status}: "))[0].strip() for v in self.violations}


def worst_event(report: dict) -> dict | None:
    """A driveability report's worst event: the lowest grade, or where none is graded the highest
    peak jerk of the events the driver's brake had no part in (its class, start, grade, the
    feature that limits it, its peak jerk)."""
    events = report.get("events", [])
    graded = [e for e in events if e["grade"] is not None]
    unbraked = [e for e in events if not e.get("braking")]
    if graded:
        event = min(graded, key=lambda e: e["grade"])
    elif unbraked:
        event = max(unbraked, key=lambda e: e["features"]["peak_jerk_mps3"])
    else:
        return None
    return {"class": event["class"], "start_s": event["start_s"], "grade": event["grade"],
            "limited_by": event["limited_by"], "peak_jerk_mps3": event["features"]["peak_jerk_mps3"]}


def judge_drive(seed: int, ranges: DriveRanges = DriveRanges(), vehicle: str = "",
                calibration: str = "", rating=None) -> DriveOutcome:
    """Run random drive `seed` on this process's plant and judge it (with the bundled Focus, or the
    `vehicle` and `calibration` files given; its driveability events graded by `rating`, if given)."""
    import tempfile

    from dct_cosim.analysis.metrics import compute_metrics
    from dct_cosim.analysis.rating import NO_RATING
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario
    from dct_cosim.studies.executors import worker_plant

    document = random_drive(seed, ranges, vehicle, calibration)
    with tempfile.TemporaryDirectory(prefix="dct-drive-") as folder:
        scenario = load_scenario(write_drive(document, Path(folder) / f"{document['name']}.toml"))
    result = run(scenario, plant=worker_plant(scenario.vehicle.gearbox.model), progress=False)
    metrics = compute_metrics(result, rating or NO_RATING)
    return DriveOutcome(seed, result.status, violations(result, metrics), document,
                        worst_event(metrics["driveability"]))


def run_drives(seeds: list[int], jobs: int = 1, ranges: DriveRanges = DriveRanges(), vehicle: str = "",
               calibration: str = "", rating=None):
    """Judge random drives on `jobs` local processes (on the given car: see `judge_drive`); yields
    each DriveOutcome as it finishes."""
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from multiprocessing import get_context

    from dct_cosim.studies.executors import close_worker_plant, worker_start

    if jobs <= 1:
        try:
            for seed in seeds:
                yield judge_drive(seed, ranges, vehicle, calibration, rating)
        finally:
            close_worker_plant()
        return
    with ProcessPoolExecutor(jobs, mp_context=get_context("fork"), initializer=worker_start) as pool:
        futures = [pool.submit(judge_drive, seed, ranges, vehicle, calibration, rating) for seed in seeds]
        for future in as_completed(futures):
            yield future.result()


def failure_table(outcomes: list[DriveOutcome]) -> dict[str, list[int]]:
    """The seeds of the failed drives by cause (a drive with several causes is under each)."""
    table: dict[str, list[int]] = {}
    for outcome in sorted(outcomes, key=lambda o: o.seed):
        for cause in sorted(outcome.causes):
            table.setdefault(cause, []).append(outcome.seed)
    return table
