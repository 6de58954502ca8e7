"""Driveability events and their features: what a driver feels of a run, event by event.

`find_events` finds launches, tip-ins and tip-outs in gear, shifts (by type, kick-down, skip and
change of mind from the controller's log; from the engaged gear when there is no log), stops and
creep in any run's signals; `event_features` measures each from the vehicle's longitudinal
acceleration; `rating.rate_events` grades them on the 1-10 scale through a rating model. The
signals come from a `Signals` (a run's result, or the arrays of a measured log), so a run and a
log of the same drive are rated by the same code. The definitions, the filter and the rating
model's assumptions are in docs/driveability.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from dct_cosim.analysis.filters import JERK_FILTER_HZ, engaged_gear, lowpass, vibration_dose_value
from dct_cosim.analysis.rating import NO_RATING, RatingModel, rate_events

EventKind = Literal["launch", "tip_in", "tip_out", "shift", "stop", "creep"]

STANDSTILL_MPS = 0.3 / 3.6     # slower than this the car stands
STOP_FROM_MPS = 3.0 / 3.6      # a stop is one from at least this fast
MOVING_MPS = 5.0 / 3.6         # a tip-in or tip-out is one in gear at least this fast
PEDAL_PRESSED = 0.05           # a pedal above this is pressed (a launch begins as it crosses it)
PEDAL_MOVE = 0.1               # a tip-in or tip-out moves the pedal at least this far ...
PEDAL_MOVE_S = 0.5             # ... within this time
RESPONSE_MPS2 = 0.1            # the response delay ends once the acceleration has changed this much
EVENT_S = 1.5                  # a tip-in or tip-out is rated over this long after the pedal moved
LAUNCH_S = 4.0                 # a launch is rated up to this long, or to 20 km/h, or to its first shift
LAUNCH_END_MPS = 20.0 / 3.6
CREEP_MPS = 10.0 / 3.6         # off both pedals below this speed for CREEP_S the car creeps
CREEP_S = 1.0
BEFORE_S = 0.2                 # the acceleration before an event: its mean over this long
SETTLED_S = 0.3                # the acceleration an event settles to: its mean over its last this long
SHIFT_TAIL_S = 0.3             # a shift is rated up to this long after its end (the lock-up's shuffle)
MAX_SAMPLES = 1 << 20          # a run with more kept samples is not rated (its signals would be held whole)


class Signals(Protocol):
    """What events and features are read from: a run's result, or a measured log's arrays."""

    @property
    def sample_s(self) -> float: ...

    def signal(self, name: str) -> np.ndarray: ...


@dataclass
class ArraySignals:
    """Signals held as arrays (a measured log resampled to a uniform step): name -> values."""

    sample_s: float
    values: Mapping[str, np.ndarray]

    def signal(self, name: str) -> np.ndarray:
        try:
            return np.asarray(self.values[name], dtype=float)
        except KeyError:
            raise KeyError(f"the signals have no {name!r} (they have {', '.join(sorted(self.values))})") from None


@dataclass
class Event:
    """One thing a driver feels: its kind, its class (the rating model's key), its time window."""

    kind: EventKind
    event_class: str         # e.g. launch, tip_in, power_on_upshift, kick_down, stop
    start_s: float
    end_s: float
    detail: dict = field(default_factory=dict)   # gears, reason, ... (shifts)
    features: dict[str, float] = field(default_factory=dict)
    grade: float | None = None
    limited_by: str | None = None

    def record(self) -> dict:
        """The event as metrics.json holds it."""
        return {"kind": self.kind, "class": self.event_class, "start_s": self.start_s, "end_s": self.end_s,
                **self.detail, "features": self.features, "grade": self.grade, "limited_by": self.limited_by}


def _edges(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices where `mask` turns true, and where it turns false again (len if never)."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    change = np.diff(padded)
    return np.flatnonzero(change == 1), np.flatnonzero(change == -1)


def shift_class(shift: Mapping) -> str:
    """The rating class of a logged shift: a kick-down, a change of mind, or its power type."""
    if shift.get("reason") == "kick-down":
        return "kick_down"
    if shift.get("reason") == "change of mind" or shift.get("turned"):
        return "change_of_mind"
    return str(shift["kind"])


def shifts_from_gear(time: np.ndarray, gear: np.ndarray, pedal: np.ndarray, shift_s: float = 0.6) -> list[dict]:
    """Shifts read from an engaged-gear signal (a measured log without the controller's log): each
    change between two forward gears, over `shift_s` before it, typed by the pedal."""
    shifts = []
    for k in np.flatnonzero(np.diff(gear) != 0) + 1:
        before, after = int(gear[k - 1]), int(gear[k])
        if before < 1 or after < 1:
            continue
        power = "power_on" if pedal[k] > PEDAL_PRESSED else "power_off"
        shifts.append({"from_gear": before, "to_gear": after, "start_s": float(time[k]) - shift_s,
                       "end_s": float(time[k]), "kind": f"{power}_{'upshift' if after > before else 'downshift'}",
                       "reason": "", "completed": True})
    return shifts


def find_events(time: np.ndarray, signals: Signals, shifts: Sequence[Mapping]) -> list[Event]:
    """The events of a run or a log, in time order: `shifts` as logged (or `shifts_from_gear`), and
    the launches, tip-ins, tip-outs, stops and creep its pedal, brake and speed show."""
    pedal, speed = signals.signal("throttle"), np.abs(signals.signal("vehicle_speed"))
    brake = signals.signal("brake_torque")
    dt = signals.sample_s
    end = float(time[-1])
    events = []
    busy = []  # the shifts' windows: no tip-in or tip-out inside one (the shift is the event)
    for shift in shifts:
        if shift.get("end_s") is None:
            continue
        start_s, end_s = float(shift["start_s"]), float(shift["end_s"])
        busy.append((start_s, end_s))
        detail = {key: shift[key] for key in ("from_gear", "to_gear", "reason") if key in shift}
        detail["shift_type"] = shift["kind"]
        detail["skip"] = abs(int(shift["to_gear"]) - int(shift["from_gear"])) > 1
        events.append(Event("shift", shift_class(shift), start_s, min(end_s + SHIFT_TAIL_S, end), detail))
    starts = [s for s, _ in busy]
    # launches: the pedal pressed with the car standing
    pressed_at, _ = _edges(pedal > PEDAL_PRESSED)
    for k in pressed_at:
        if speed[k] >= STANDSTILL_MPS:
            continue
        stop = k + int(LAUNCH_S / dt)
        fast = np.flatnonzero(speed[k:stop] > LAUNCH_END_MPS)
        stop = min(k + int(fast[0]) if len(fast) else stop, len(time) - 1)
        first_shift = min((s for s in starts if s > time[k]), default=math.inf)
        events.append(Event("launch", "launch", float(time[k]), min(float(time[stop]), first_shift)))
    # tip-ins and tip-outs: the pedal moved PEDAL_MOVE within PEDAL_MOVE_S, moving in gear, no shift near
    lag = max(int(round(PEDAL_MOVE_S / dt)), 1)
    if len(pedal) > lag:
        moved = pedal[lag:] - pedal[:-lag]
        moves: tuple[tuple[EventKind, np.ndarray], ...] = (("tip_in", moved >= PEDAL_MOVE),
                                                           ("tip_out", moved <= -PEDAL_MOVE))
        for kind, mask in moves:
            rising, _ = _edges(mask)
            last_end = -math.inf
            sign = 1.0 if kind == "tip_in" else -1.0
            for k in rising:  # PEDAL_MOVE_S before the pedal had moved that far: the move began since
                began = np.flatnonzero(sign * np.diff(pedal[k:k + lag + 1]) > 1e-9)
                k = k + int(began[0]) if len(began) else k
                t0 = float(time[k])
                if speed[k] < MOVING_MPS or t0 < last_end:
                    continue
                stop_s = min(t0 + EVENT_S, end)
                if any(s - 0.2 < stop_s and t0 < e for s, e in busy):
                    continue
                events.append(Event(kind, kind, t0, stop_s))
                last_end = stop_s
    # stops: the car comes to a standstill from STOP_FROM_MPS or faster (not a car held at the
    # creep's edge, crossing the standstill speed to and fro)
    stopped_at, moved_at = _edges(speed < STANDSTILL_MPS)
    for k in stopped_at[stopped_at > 0]:
        rolling_from = int(np.max(moved_at[moved_at < k], initial=0))  # the end of the standstill before
        if np.max(speed[rolling_from:k]) >= STOP_FROM_MPS:
            events.append(Event("stop", "stop", max(float(time[k]) - 1.0, 0.0), min(float(time[k]) + 0.5, end)))
    # creep: off both pedals, rolling slowly, for CREEP_S
    creeping = (pedal <= 0.02) & (brake <= 0.0) & (speed > STANDSTILL_MPS) & (speed < CREEP_MPS)
    on, off = _edges(creeping)
    for a, b in zip(on, off, strict=True):
        if (b - a) * dt >= CREEP_S:
            events.append(Event("creep", "creep", float(time[a]), float(time[min(b, len(time) - 1)])))
    return sorted(events, key=lambda e: (e.start_s, e.kind))


# -- features -------------------------------------------------------------------------------------

def filtered_acceleration(signals: Signals) -> np.ndarray:
    """The longitudinal acceleration, zero-phase low-passed at JERK_FILTER_HZ (as the jerk is)."""
    return lowpass(signals.signal("vehicle_acceleration"), signals.sample_s, JERK_FILTER_HZ)


def response_delay(time: np.ndarray, acceleration: np.ndarray, start: int, rising: bool = True) -> float | None:
    """Seconds from sample `start` (the pedal's move) to the first change of the acceleration by
    RESPONSE_MPS2 in the pedal's direction (None if it never changes that much)."""
    change = (acceleration[start:] - acceleration[start]) * (1.0 if rising else -1.0)
    reached = np.flatnonzero(change >= RESPONSE_MPS2)
    return float(time[start + reached[0]] - time[start]) if len(reached) else None


def kick(acceleration: np.ndarray, settled: float, rising: bool = True) -> float:
    """m/s2 the acceleration overshoots what it settles to (in the pedal's direction; 0 if none)."""
    overshoot = (np.max(acceleration) - settled) if rising else (settled - np.min(acceleration))
    return max(float(overshoot), 0.0)


def torque_hole(time: np.ndarray, acceleration: np.ndarray, before: float) -> tuple[float, float]:
    """Depth (m/s2) of the acceleration's dip below `before`, and how long it stays below half its depth."""
    depth = max(float(before - np.min(acceleration)), 0.0)
    if depth <= 0.0 or len(time) < 2:
        return 0.0, 0.0
    below = acceleration < before - 0.5 * depth
    return depth, float(np.count_nonzero(below) * (time[1] - time[0]))


def shuffle(acceleration: np.ndarray, settled: float) -> tuple[float, float]:
    """The driveline's oscillation about what the acceleration settles to: its first swing (peak to
    the next opposite peak, m/s2) and its decay (the second swing over the first; 0 if it dies out)."""
    x = acceleration - settled
    slope = np.diff(x)
    turns = np.flatnonzero(np.sign(slope[1:]) != np.sign(slope[:-1])) + 1  # local extrema
    peaks = [x[k] for k in turns]
    if len(peaks) < 2:
        return 0.0, 0.0
    swings = [abs(b - a) for a, b in zip(peaks[:-1], peaks[1:], strict=True)]
    first = max(swings[:2])
    k = swings.index(first)
    decay = swings[k + 2] / first if k + 2 < len(swings) and first > 0.0 else 0.0  # same phase, one period on
    return float(first), float(decay)


def event_features(event: Event, time: np.ndarray, acceleration: np.ndarray, dt: float,
                   shift: Mapping | None = None) -> dict[str, float]:
    """The features of one event from the filtered acceleration (docs/driveability.md)."""
    first = int(np.searchsorted(time, event.start_s))
    last = max(int(np.searchsorted(time, event.end_s, side="right")), first + 1)
    a = acceleration[first:last]
    t = time[first:last]
    jerk = np.gradient(a, dt) if len(a) > 1 else np.zeros(len(a))
    before_from = int(np.searchsorted(time, event.start_s - BEFORE_S))
    before = float(np.mean(acceleration[before_from:first + 1]))
    tail = max(int(SETTLED_S / dt), 1)
    settled = float(np.mean(a[-tail:]))
    features: dict[str, float] = {
        "peak_jerk_mps3": float(np.max(np.abs(jerk))) if len(jerk) else 0.0,
        "rms_jerk_mps3": float(np.sqrt(np.mean(jerk**2))) if len(jerk) else 0.0,
        "vdv": vibration_dose_value(a - before, dt),
        "duration_s": float(event.end_s - event.start_s),
    }
    rising = event.kind != "tip_out"
    if event.kind in ("launch", "tip_in", "tip_out") or event.event_class == "kick_down":
        delay = response_delay(time, acceleration, first, rising)
        if delay is not None:
            features["response_delay_s"] = delay
        features["kick_mps2"] = kick(a, settled, rising)
    if event.kind == "shift":
        end_s = shift["end_s"] if shift is not None and shift.get("end_s") is not None else event.end_s
        features["duration_s"] = float(end_s - event.start_s)
        inside = t <= end_s
        if str(event.detail.get("shift_type", "")).endswith("upshift") and np.any(inside):
            depth, width = torque_hole(t[inside], a[inside], before)
            features["torque_hole_mps2"], features["torque_hole_s"] = depth, width
        for key in ("engine_flare_rpm", "tie_up_Nm"):
            if shift is not None and key in shift:
                features[key] = float(shift[key])
    if event.kind in ("launch", "tip_in", "tip_out", "shift"):
        swing, decay = shuffle(a, settled)
        features["shuffle_mps2"], features["shuffle_decay"] = swing, decay
    return features


def driveability(time: np.ndarray, signals: Signals, shifts: Sequence[Mapping],
                 model: RatingModel = NO_RATING) -> dict:
    """Events, their features and grades of a run or a log: what metrics.json keeps as
    `driveability` (`events`: one record each; `classes`: per class count and grades)."""
    acceleration = filtered_acceleration(signals)
    events = find_events(time, signals, shifts)
    by_start = {(float(s["start_s"])): s for s in shifts}
    brake = signals.signal("brake_torque")
    for event in events:
        shift = by_start.get(event.start_s) if event.kind == "shift" else None
        event.features = event_features(event, time, acceleration, signals.sample_s, shift)
        # the driver's brake in the window: what the car does there is partly the driver's doing
        window = brake[int(np.searchsorted(time, event.start_s)):int(np.searchsorted(time, event.end_s, "right"))]
        event.detail["braking"] = bool(len(window) and np.max(window) > 0.0)
    report = rate_events(events, model)
    report["events"] = [event.record() for event in events]
    return report


def run_driveability(result, model: RatingModel = NO_RATING) -> dict:
    """`driveability` of a run's result (its logged shifts); a run of more than MAX_SAMPLES kept
    samples says it was not rated, and why."""
    if len(result.times) > MAX_SAMPLES:
        return {"model": model.source, "classes": {}, "events": [],
                "skipped": f"{len(result.times)} samples kept: more than {MAX_SAMPLES} are not rated (record "
                           f"coarser, or rate parts of the run)"}
    return driveability(result.time, result, result.shifts, model)



def trace_driveability(time: np.ndarray, signals: Mapping[str, np.ndarray],
                       times: Mapping[str, np.ndarray] | None = None, shifts: Sequence[Mapping] | None = None,
                       model: RatingModel = NO_RATING) -> dict:
    """`driveability` of a recorded trace (a result's CSV, NPZ or MDF4, or a measured log through
    compare's mapping): its signals on one uniform step (a signal with its own time base
    interpolated onto it), the acceleration from `vehicle_acceleration` or else the speed's
    gradient, no brake if the log has none; `shifts` as given, else read from the engaged gear
    where the log has the gear selections and clutch capacities, else none."""
    times = times or {}
    step = float(np.median(np.diff(time)))
    grid = time[0] + np.arange(int(round((time[-1] - time[0]) / step)) + 1) * step
    missing = [name for name in ("throttle", "vehicle_speed") if name not in signals]
    if missing:
        raise KeyError(f"the log has no {', '.join(missing)}: driveability events need the pedal and the speed")

    def on_grid(name: str) -> np.ndarray:
        return np.interp(grid, times.get(name, time), signals[name])

    values = {name: on_grid(name) for name in signals}
    values.setdefault("brake_torque", np.zeros_like(grid))
    if "vehicle_acceleration" not in values:
        values["vehicle_acceleration"] = np.gradient(values["vehicle_speed"], step)
    log = ArraySignals(step, values)
    if shifts is None:
        geared = all(name in values for name in ("gear_odd", "gear_even", "clutch1_capacity", "clutch2_capacity"))
        if geared:
            shifts = shifts_from_gear(grid, engaged_gear(log.signal), values["throttle"])
        else:
            shifts = []
    return driveability(grid, log, shifts, model)
