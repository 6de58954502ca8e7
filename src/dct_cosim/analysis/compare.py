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
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dct_cosim.contract import INPUTS, OUTPUTS, nearest_name
from dct_cosim.figures import figure_png
from dct_cosim.files import read_toml_file, write_atomic

DEFAULT_SIGNALS = ["engine_speed", "clutch_input_speed", "output_shaft_speed", "wheel_speed", "vehicle_speed"]
DEFAULT_BAND = {"rms": 0.02, "max": 0.05}  # fractions of the signal's range


@dataclass
class Trace:
    """Named signals on a time grid; a signal recorded at its own rate has its own time base."""

    label: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    times: dict[str, np.ndarray] = field(default_factory=dict)

    def time_of(self, name: str) -> np.ndarray:
        return self.times.get(name, self.time)

    def shifted(self, offset: float) -> Trace:
        """The same trace with every time base moved by `offset` seconds."""
        return Trace(self.label, self.time + offset, self.signals, {n: t + offset for n, t in self.times.items()})


class CompareError(ValueError):
    """A side of a comparison cannot be read."""


def load_trace(path: Path | str, mapping: Path | str | None = None) -> Trace:
    """A result folder (its timeseries.npz, .csv or .mf4, whichever `--format` wrote), a
    timeseries.npz, or a CSV or MDF4 log (with a mapping file for foreign ones)."""
    path = Path(path)
    if path.is_dir():
        found = [path / name for name in ("timeseries.npz", "timeseries.csv", "timeseries.mf4")
                 if (path / name).is_file()]
        if not found:
            raise CompareError(f"{path}: a folder without timeseries.npz, timeseries.csv or timeseries.mf4 "
                               f"(expected a result folder)")
        path = found[0]
    if not path.is_file():
        raise CompareError(f"{path}: not found (expected a result folder, a .npz or a .csv file)")
    if path.suffix.lower() in (".mf4", ".mdf"):
        return _mdf_trace(path, mapping)
    if path.suffix == ".npz":
        try:
            data = np.load(path)
            names = [str(n) for n in data["names"]]
            return Trace(str(path.parent), data["time"], {n: data[n] for n in names})
        except (OSError, KeyError, ValueError) as error:
            raise CompareError(f"{path}: not a dct-cosim time series ({error})") from error
    table = _read_csv(path)
    columns = list(table)
    if mapping is None:
        if "time" not in table:
            raise CompareError(f"{path}: no 'time' column; give a mapping file for a foreign log")
        return _checked_trace(path, table.pop("time"), table)
    spec = read_toml_file(Path(mapping), CompareError)
    time_column = spec.get("time", "time")
    if not isinstance(time_column, str):
        raise CompareError(f"{mapping}: key 'time': expected a column name, found {time_column!r}")
    if time_column not in table:
        raise CompareError(f"{mapping}: key 'time': column {time_column!r} not in {path} (has {columns})")
    signals = {}
    for signal, (column, scale, offset) in _mapped(mapping, spec, "column").items():
        if column not in table:
            raise CompareError(f"{mapping}: key 'columns.{signal}': column {column!r} not in {path} (has {columns})")
        signals[signal] = table[column] * scale + offset
    scale = spec.get("time_scale", 1.0)
    if not isinstance(scale, (int, float)) or not scale > 0:
        raise CompareError(f"{mapping}: key 'time_scale': expected a positive number, found {scale!r}")
    return _checked_trace(path, table[time_column] * float(scale), signals)


MODEL_SIGNALS = [*OUTPUTS, *INPUTS]  # what a mapping file may map a log's columns to
MAPPING_KEYS = {  # the keys of a mapping file, for a CSV log (column) and an MDF4 log (channel), declared once
    "column": {"time": "the log's time column (required)", "time_scale": "seconds per unit of it (default 1)",
               "columns": "model signal = column name, or { column, scale, offset }"},
    "channel": {"columns": "model signal = channel name, or { channel, scale, offset } (units from the file)"},
}
BAND_KEYS = {  # a tolerance file: [signal] with these, fractions of the signal's range in the run
    "rms": f"the RMS error allowed (default {DEFAULT_BAND['rms']})",
    "max": f"the largest error allowed (default {DEFAULT_BAND['max']})",
}


def _mapped(mapping: Path | str, spec: dict, source: str) -> dict[str, tuple[str, float, float]]:
    """The [columns] of a mapping file: model signal -> (column or channel name, scale, offset);
    an entry is a name or { column/channel = ..., scale = ..., offset = ... }. Every key is checked:
    an unknown one, or a model signal the model does not have, is an error naming it (a misspelled
    signal would otherwise drop out of the comparison); two signals from one column are said."""
    known = MAPPING_KEYS[source]
    for key in spec:
        if key not in known:
            why = " (an MDF4 channel has its own time base)" if key.startswith("time") and source == "channel" else ""
            raise CompareError(f"{mapping}: unknown key {key!r}{why}; expected {', '.join(known)}")
    entries = spec.get("columns", {})
    if not isinstance(entries, dict) or not entries:
        raise CompareError(f"{mapping}: key 'columns': expected a table of model signal = {source} entries")
    mapped = {}
    for signal, entry in entries.items():
        entry = {source: entry} if isinstance(entry, str) else entry
        if (not isinstance(entry, dict) or not set(entry) <= {source, "column", "scale", "offset"}
                or not all(isinstance(entry.get(k, 1.0), (int, float)) for k in ("scale", "offset"))):
            raise CompareError(f"{mapping}: key 'columns.{signal}': expected a {source} name or "
                               f"{{ {source}, scale, offset }}, found {entry!r}")
        if signal not in MODEL_SIGNALS:
            near = nearest_name(signal, MODEL_SIGNALS)
            raise CompareError(f"{mapping}: key 'columns.{signal}': the model has no signal {signal!r}"
                               + (f" (did you mean {near!r}?)" if near else ""))
        column = entry.get(source, entry.get("column"))
        if not isinstance(column, str):
            raise CompareError(f"{mapping}: key 'columns.{signal}': expected a {source} name, found {column!r}")
        mapped[signal] = (column, float(entry.get("scale", 1.0)), float(entry.get("offset", 0.0)))
    by_source: dict[str, list[str]] = {}
    for signal, (name, _, _) in mapped.items():
        by_source.setdefault(name, []).append(signal)
    for name, signals in by_source.items():
        if len(signals) > 1:
            print(f"dct-cosim: warning: {mapping}: {source} {name!r} is mapped to {len(signals)} model signals "
                  f"({', '.join(signals)})", file=sys.stderr)
    return mapped


def _mdf_trace(path: Path, mapping: Path | str | None) -> Trace:
    """A measured MDF4 log: mapped channels, converted to SI, each on its own time base."""
    from dct_cosim.analysis.mdf import MdfError, read_channels, to_si

    try:
        channels, ambiguous = read_channels(path)
        if mapping is None:  # a file of our own, or one with the model's names
            entries = {name: (name, 1.0, 0.0) for name in channels}
        else:
            entries = _mapped(mapping, read_toml_file(Path(mapping), CompareError), "channel")
        signals, times = {}, {}
        for signal, (name, scale, offset) in entries.items():
            if name in ambiguous:
                options = ", ".join(f"'{name}[group {g}]'" for g in ambiguous[name])
                raise CompareError(f"{path}: channel {name!r} (for {signal}) is in {len(ambiguous[name])} groups; "
                                   f"map one of {options}")
            if name not in channels:
                raise CompareError(f"{path}: no channel {name!r} (for {signal}); it has {sorted(channels)[:20]}")
            time, samples, unit = channels[name]
            if len(time) < 2:
                raise CompareError(f"{path}: channel {name!r} has fewer than two samples")
            if samples.dtype.kind not in "fiu":
                raise CompareError(f"{path}: channel {name!r} (for {signal}) holds {samples.dtype} values, not numbers")
            bad = int(np.count_nonzero(~np.isfinite(samples)))
            if bad:  # as the CSV path: a comparison over NaN would print NaN and say nothing
                raise CompareError(f"{path}: channel {name!r} (for {signal}) has {bad} non-finite samples "
                                   f"(NaN or inf) of {len(samples)}")
            signals[signal] = to_si(path, name, samples, unit) * scale + offset
            times[signal] = time
    except MdfError as error:
        raise CompareError(str(error)) from error
    for signal, time in times.items():
        if not np.all(np.isfinite(time)) or np.any(np.diff(time) <= 0):
            raise CompareError(f"{path}: the time base of {signal!r} is not strictly increasing")
    base = max(times.values(), key=len) if times else np.zeros(2)
    return Trace(str(path), base, signals, times)


def align(first: Trace, second: Trace, signal: str, value: float) -> Trace:
    """`second` moved in time so that `signal` first crosses `value` at the same time in both."""
    crossings = []
    for trace in (first, second):
        if signal not in trace.signals:
            raise CompareError(f"--align: signal {signal!r} is missing from {trace.label}")
        samples, time = trace.signals[signal], trace.time_of(signal)
        above = samples >= value
        change = np.nonzero(above[1:] != above[:-1])[0]
        if len(change) == 0:
            raise CompareError(f"--align: {signal} never crosses {value:g} in {trace.label}")
        k = change[0]
        fraction = (value - samples[k]) / (samples[k + 1] - samples[k])
        crossings.append(time[k] + fraction * (time[k + 1] - time[k]))
    return second.shifted(crossings[0] - crossings[1])


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV log by header name (units in brackets dropped); every cell a number."""
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError as error:
        raise CompareError(f"{path}: not UTF-8 text") from error
    if len(lines) < 3:
        raise CompareError(f"{path}: expected a header line and at least two rows of numbers")
    columns = [h.split(" [")[0].strip() for h in lines[0].split(",")]
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(columns):
            raise CompareError(f"{path}: line {number}: {len(cells)} values for {len(columns)} columns")
        try:
            rows.append([float(cell) for cell in cells])
        except ValueError as error:
            raise CompareError(f"{path}: line {number}: not a number ({error})") from error
    if len(rows) < 2:
        raise CompareError(f"{path}: expected at least two rows of numbers, found {len(rows)}")
    values = np.array(rows, ndmin=2)
    return {name: values[:, i] for i, name in enumerate(columns)}


def _checked_trace(path: Path, time: np.ndarray, signals: dict[str, np.ndarray]) -> Trace:
    if not np.all(np.isfinite(time)) or np.any(np.diff(time) <= 0):
        raise CompareError(f"{path}: the time column must be finite and strictly increasing")
    for name, values in signals.items():
        if not np.all(np.isfinite(values)):
            raise CompareError(f"{path}: signal {name!r} has values that are not finite")
    return Trace(str(path), time, signals)


def load_bands(path: Path | str, signals: list[str] | None = None) -> dict[str, dict[str, float]]:
    """Tolerance bands from TOML: [signal] rms = ..., max = ... (fractions of the range)."""
    path = Path(path)
    data = read_toml_file(path, CompareError)
    known = set(signals) if signals else set(DEFAULT_SIGNALS)
    bands = {}
    for name, band in data.items():
        if not isinstance(band, dict):
            raise CompareError(f"{path}: key '{name}': expected a table {{ rms = ..., max = ... }}, found {band!r}")
        if name not in known:
            raise CompareError(f"{path}: key '{name}': not a compared signal (expected one of {sorted(known)})")
        for key, value in band.items():
            if key not in BAND_KEYS:
                raise CompareError(f"{path}: key '{name}.{key}': unknown band (expected rms or max)")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise CompareError(f"{path}: key '{name}.{key}': expected a fraction >= 0, found {value!r}")
        bands[name] = {k: float(v) for k, v in band.items()}
    return bands


def compare(first: Trace, second: Trace, signals: list[str] | None = None,
            bands: dict[str, dict[str, float]] | None = None) -> dict:
    """Per-signal errors of `second` against `first` and a pass/fail verdict."""
    signals = signals or [s for s in DEFAULT_SIGNALS if s in first.signals and s in second.signals]
    if not signals:
        raise CompareError(f"{first.label} and {second.label} have no signal in common to compare "
                           f"(looked for {', '.join(DEFAULT_SIGNALS)}; name them with --signals or map them)")
    bands = bands or {}
    for name in signals:
        if name not in first.signals or name not in second.signals:
            side = first.label if name not in first.signals else second.label
            raise CompareError(f"signal {name!r} is missing from {side}")
    start = max(trace.time_of(n)[0] for n in signals for trace in (first, second))
    stop = min(trace.time_of(n)[-1] for n in signals for trace in (first, second))
    if not stop > start:
        raise CompareError(f"{first.label} ({first.time[0]:g}..{first.time[-1]:g} s) and {second.label} "
                           f"do not overlap in time (common window {start:g}..{stop:g} s)")
    report: dict[str, Any] = {"first": first.label, "second": second.label, "window_s": [float(start), float(stop)],
                              "signals": {}}
    passed = True
    for name in signals:
        # on the first side's time base for this signal, the second interpolated onto it
        time = first.time_of(name)
        window = (time >= start - 1e-12) & (time <= stop + 1e-12)
        a = first.signals[name][window]
        b = np.interp(time[window], second.time_of(name), second.signals[name])
        error = b - a
        scale = float(np.ptp(a)) or max(float(np.max(np.abs(a))), 1e-12)
        band = {**DEFAULT_BAND, **bands.get(name, {})}
        entry: dict[str, Any] = {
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
        axis.plot(second.time_of(name), second.signals[name], "--", label=Path(second.label).name or second.label)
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
