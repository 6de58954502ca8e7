"""Measured-log targets: a sweep or calibration fits its runs to a measured log (CSV or MDF4)
with a mapping of its channels onto the model's signals; `fit_error` is a run's mean RMS error
against it, over the range of each signal."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Target:
    """A measured log the runs are fitted to: its file, mapping, signals and alignment."""

    log: str
    mapping: str | None
    signals: tuple[str, ...]
    align: tuple[str, float] | None = None


_LOGS: dict[Target, Any] = {}  # each worker reads a target log once


TARGET_KEYS = {  # the keys of a sweep's or calibration problem's [target] table, declared once
    "log": "the measured log, .mf4 or .csv, relative to the file (required)",
    "map": "its mapping file (columns or channels onto the model's signals)",
    "signals": "the model signals to fit (required)",
    "align_signal": "a signal whose first crossing of align_value aligns the log with each run",
    "align_value": "the value it crosses",
}


def load_target(table: Any, path: Path, error: type[ValueError]) -> Target:
    """The [target] table of a sweep or calibration file; the log is read once to check it."""
    from dct_cosim.analysis.compare import CompareError, load_trace

    if not isinstance(table, dict):
        raise error(f"{path}: key 'target': expected a table with log, signals (and map, align_signal)")
    unknown = sorted(set(table) - set(TARGET_KEYS))
    if unknown:
        raise error(f"{path}: unknown key 'target.{unknown[0]}' (expected one of {', '.join(sorted(TARGET_KEYS))})")
    log, mapping, signals = table.get("log"), table.get("map"), table.get("signals")
    if not isinstance(log, str):
        raise error(f"{path}: key 'target.log': expected the path of a measured log (.mf4 or .csv)")
    if mapping is not None and not isinstance(mapping, str):
        raise error(f"{path}: key 'target.map': expected the path of a mapping file")
    if not isinstance(signals, list) or not signals or not all(isinstance(s, str) for s in signals):
        raise error(f"{path}: key 'target.signals': expected a list of model signal names")
    align = None
    if "align_signal" in table:
        value = table.get("align_value")
        if not isinstance(table["align_signal"], str) or not isinstance(value, (int, float)):
            raise error(f"{path}: keys 'target.align_signal', 'target.align_value': expected a signal and a number")
        align = (table["align_signal"], float(value))
    target = Target(str((path.parent / log).resolve()), str((path.parent / mapping).resolve()) if mapping else None,
                    tuple(signals), align)
    try:
        trace = load_trace(target.log, target.mapping)
    except CompareError as failure:
        raise error(f"{path}: key 'target.log': {failure}") from failure
    missing = [s for s in signals if s not in trace.signals]
    if missing:
        raise error(f"{path}: key 'target.signals': {missing} not in the log {target.log}")
    return target


def fit_error(result, target: Target) -> float:
    """Mean over the target's signals of the RMS error against the log, as a fraction of each
    signal's range in the log."""
    from dct_cosim.analysis.compare import Trace, align, compare, load_trace
    from dct_cosim.contract import OUTPUTS

    if target not in _LOGS:
        _LOGS[target] = load_trace(target.log, target.mapping)
    measured = _LOGS[target]
    run = Trace(result.scenario.name, result.time, {n: result.signal(n) for n in OUTPUTS})
    if target.align:
        run = align(measured, run, *target.align)
    report = compare(measured, run, list(target.signals))
    return float(np.mean([entry["rms_normalised"] for entry in report["signals"].values()]))
