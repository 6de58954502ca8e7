"""Compare two runs, or a run and a measured log, signal by signal against tolerance bands.

A side is a result folder (its timeseries.npz) or a CSV file; a CSV from a test vehicle
comes with a mapping file (TOML) that names its time column, the model signal each of its
columns stands for and, if needed, a scale (for example rpm to rad/s):

    time = "t_s"
    [columns]
    engine_speed = { column = "EngSpd_rpm", scale = 0.10471975511965977 }
    vehicle_speed = { column = "VehSpd_kmh", scale = 0.2777777777777778 }

The second side is interpolated onto the time grid of the first where both exist.
Errors are reported as maximum absolute, RMS and both normalised by the range of the
first side's signal; a signal passes when both normalised errors are within its band.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dct_cosim.results import figure_png, write_atomic

DEFAULT_SIGNALS = ["engine_speed", "clutch_input_speed", "output_shaft_speed", "wheel_speed", "vehicle_speed"]
DEFAULT_BAND = {"rms": 0.02, "max": 0.05}  # fractions of the signal's range


@dataclass
class Trace:
    """Named signals on a time grid."""

    label: str
    time: np.ndarray
    signals: dict[str, np.ndarray]


class CompareError(ValueError):
    """A side of a comparison cannot be read."""


def load_trace(path: Path | str, mapping: Path | str | None = None) -> Trace:
    """A result folder, a timeseries.npz, or a CSV (with a mapping file for foreign logs)."""
    path = Path(path)
    if path.is_dir():
        path = path / "timeseries.npz"
    if not path.is_file():
        raise CompareError(f"{path}: not found (expected a result folder, a .npz or a .csv file)")
    if path.suffix == ".npz":
        data = np.load(path)
        names = [str(n) for n in data["names"]]
        return Trace(str(path.parent), data["time"], {n: data[n] for n in names})
    header = path.read_text().splitlines()[0].split(",")
    columns = [h.split(" [")[0].strip() for h in header]
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    table = {name: values[:, i] for i, name in enumerate(columns)}
    if mapping is None:
        if "time" not in table:
            raise CompareError(f"{path}: no 'time' column; give a mapping file for a foreign log")
        return Trace(str(path), table.pop("time"), table)
    spec = tomllib.loads(Path(mapping).read_text())
    time_column = spec.get("time", "time")
    if time_column not in table:
        raise CompareError(f"{mapping}: key 'time': column {time_column!r} not in {path} (has {columns})")
    signals = {}
    for signal, entry in spec.get("columns", {}).items():
        entry = {"column": entry} if isinstance(entry, str) else entry
        column = entry.get("column")
        if column not in table:
            raise CompareError(f"{mapping}: key 'columns.{signal}': column {column!r} not in {path}")
        signals[signal] = table[column] * float(entry.get("scale", 1.0)) + float(entry.get("offset", 0.0))
    return Trace(str(path), table[time_column] * float(spec.get("time_scale", 1.0)), signals)


def compare(first: Trace, second: Trace, signals: list[str] | None = None,
            bands: dict[str, dict[str, float]] | None = None) -> dict:
    """Per-signal errors of `second` against `first` and a pass/fail verdict."""
    signals = signals or [s for s in DEFAULT_SIGNALS if s in first.signals and s in second.signals]
    bands = bands or {}
    start, stop = max(first.time[0], second.time[0]), min(first.time[-1], second.time[-1])
    window = (first.time >= start - 1e-12) & (first.time <= stop + 1e-12)
    time = first.time[window]
    report = {"first": first.label, "second": second.label, "window_s": [float(start), float(stop)], "signals": {}}
    passed = True
    for name in signals:
        if name not in first.signals or name not in second.signals:
            side = first.label if name not in first.signals else second.label
            raise CompareError(f"signal {name!r} is missing from {side}")
        a = first.signals[name][window]
        b = np.interp(time, second.time, second.signals[name])
        error = b - a
        scale = float(np.ptp(a)) or max(float(np.max(np.abs(a))), 1e-12)
        band = {**DEFAULT_BAND, **bands.get(name, {})}
        entry = {
            "max_abs": float(np.max(np.abs(error))),
            "rms": float(np.sqrt(np.mean(error**2))),
            "range": scale,
            "max_normalised": float(np.max(np.abs(error)) / scale),
            "rms_normalised": float(np.sqrt(np.mean(error**2)) / scale),
            "band": band,
        }
        entry["passed"] = entry["rms_normalised"] <= band["rms"] and entry["max_normalised"] <= band["max"]
        passed &= entry["passed"]
        report["signals"][name] = entry
    report["passed"] = bool(passed)
    return report


def plot_overlay(first: Trace, second: Trace, report: dict) -> bytes:
    """One panel per compared signal, both sides overlaid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(report["signals"])
    figure, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names)), sharex=True, squeeze=False)
    for axis, name in zip(axes[:, 0], names, strict=True):
        axis.plot(first.time, first.signals[name], label=Path(first.label).name or first.label)
        axis.plot(second.time, second.signals[name], "--", label=Path(second.label).name or second.label)
        entry = report["signals"][name]
        axis.set_title(f"{name}: rms {100 * entry['rms_normalised']:.2f} %, max {100 * entry['max_normalised']:.2f} % "
                       f"of range ({'pass' if entry['passed'] else 'FAIL'})", fontsize=9)
        axis.grid(True, lw=0.3)
        axis.legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    figure.tight_layout()
    return figure_png(figure)


def write_comparison(first: Trace, second: Trace, report: dict, out_dir: Path | str) -> None:
    out = Path(out_dir)
    write_atomic(out / "comparison.json", (json.dumps(report, indent=2) + "\n").encode())
    write_atomic(out / "comparison.png", plot_overlay(first, second, report))
