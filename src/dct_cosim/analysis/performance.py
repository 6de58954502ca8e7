"""Performance figures as road tests give them: from the moment the driver's pedal reaches the
floor, the times to the standard speeds (60 mph, 100 and 120 km/h, and on), from a standing start
the quarter mile with its time and speed, each also with the 1 ft rollout that US magazines leave
out of their figures; from a rolling start (a kick-down, 80-120 km/h) the times from that speed."""

from __future__ import annotations

import math

import numpy as np

from dct_cosim.inputs.cycles import KMH, MILE

FULL_PEDAL = 0.99                      # the pedal counts as floored from here
TARGETS_KMH = {"60mph": 60 * MILE, "100kmh": 100.0, "120kmh": 120.0, "100mph": 100 * MILE, "160kmh": 160.0}
QUARTER_MILE_M = MILE * 1000.0 / 4     # 402.336 m
ROLLOUT_M = 0.3048                     # 1 ft: magazines start the clock when the car has rolled this far
STANDING_KMH = 1.0                     # a start below this is a standing start


def floored_span(throttle: list[tuple[float, float]], end: float) -> tuple[float, float] | None:
    """When the driver's pedal table (time, pedal; linear between its points, its last value held)
    first reaches the floor and when it next leaves it (`end` if it stays); None if it never does."""
    points = [*throttle, (max(end, throttle[-1][0]), throttle[-1][1])]
    start = None
    for (t0, p0), (t1, p1) in zip(points, points[1:], strict=False):
        if start is None:
            if p0 >= FULL_PEDAL:
                start = t0
            elif p1 >= FULL_PEDAL:
                start = t0 + (FULL_PEDAL - p0) / (p1 - p0) * (t1 - t0)
        if start is not None and p1 < FULL_PEDAL:
            return start, t0 + (p0 - FULL_PEDAL) / (p0 - p1) * (t1 - t0)
    if start is None and points[-1][1] >= FULL_PEDAL:
        start = points[-1][0]
    return None if start is None else (start, end)


def acceleration_metrics(time: np.ndarray, speed: np.ndarray, throttle: list[tuple[float, float]],
                         end_s: float | None = None) -> dict | None:
    """The run's performance figures (see the module), or None if the pedal never reaches the floor
    before the run's end (`end_s`, the last sample's time unless the samples are a window of the
    run: they must then hold the pedal's time on the floor and a sample either side)."""
    end_s = float(time[-1]) if end_s is None else end_s
    span = floored_span(throttle, end_s)
    if span is None or span[0] >= end_s:
        return None
    start, end = span
    held = (time > start) & (time <= end)
    t = np.concatenate(([start], time[held]))
    v = np.concatenate(([np.interp(start, time, speed)], speed[held]))
    from_kmh = float(v[0] / KMH)
    travelled = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    figures: dict = {"pedal_floored_s": start, "pedal_held_s": end - start, "from_kmh": from_kmh,
                     "top_speed_kmh": float(np.max(v) / KMH)}
    standing = from_kmh < STANDING_KMH
    rollout_s = _first(t, travelled, ROLLOUT_M) if standing else None
    for name, kmh in TARGETS_KMH.items():
        if kmh <= from_kmh + 1.0:
            continue
        at = _first(t, v, kmh * KMH)
        figures[f"{name}_s"] = at - start if at is not None else math.nan
        if standing:
            figures[f"{name}_rollout_s"] = at - rollout_s if at is not None and rollout_s is not None else math.nan
    if standing:
        at = _first(t, travelled, QUARTER_MILE_M)
        figures["quarter_mile_s"] = at - start if at is not None else math.nan
        figures["quarter_mile_rollout_s"] = at - rollout_s if at is not None and rollout_s is not None else math.nan
        figures["quarter_mile_kmh"] = float(np.interp(at, t, v) / KMH) if at is not None else math.nan
    return figures


def _first(time: np.ndarray, values: np.ndarray, level: float) -> float | None:
    """The first time `values` reaches `level`, interpolated between samples; None if never."""
    above = np.flatnonzero(values >= level)
    if not above.size:
        return None
    k = int(above[0])
    if k == 0:
        return float(time[0])
    fraction = (level - values[k - 1]) / (values[k] - values[k - 1])
    return float(time[k - 1] + fraction * (time[k] - time[k - 1]))


def _label(name: str) -> str:
    return name.replace("mph", " mph").replace("kmh", " km/h")


def acceleration_lines(figures: dict) -> list[str]:
    """The summary's lines on the performance figures."""
    reached = [name for name in TARGETS_KMH if math.isfinite(figures.get(f"{name}_s", math.nan))]
    if figures["from_kmh"] >= STANDING_KMH:
        parts = [f"to {_label(name)} {figures[f'{name}_s']:.2f} s" for name in reached]
        return [f"  rolling start, pedal floored at {figures['from_kmh']:.1f} km/h: "
                + (", ".join(parts) or "no standard speed reached")]
    parts = [f"0-{_label(name)} {figures[f'{name}_s']:.2f} s ({figures[f'{name}_rollout_s']:.2f} s with 1 ft rollout)"
             for name in reached]
    lines = ["  standing start: " + (", ".join(parts) or "no standard speed reached")]
    if math.isfinite(figures["quarter_mile_s"]):
        lines.append(f"  quarter mile {figures['quarter_mile_s']:.2f} s ({figures['quarter_mile_rollout_s']:.2f} s "
                     f"with rollout) at {figures['quarter_mile_kmh']:.1f} km/h")
    return lines
