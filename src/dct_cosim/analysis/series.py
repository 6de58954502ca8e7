"""Reading a run's recorded signals part by part (filters.METRIC_ROWS samples at a time): one
sample, a signal's change over the run, its least and greatest value, running sums carried across
parts. The metrics and the cycle's figures read the samples through these."""

from __future__ import annotations

import numpy as np

from dct_cosim.analysis.filters import parts
from dct_cosim.cosim.result import RunResult


def value_at(result: RunResult, name: str, index: int) -> float:
    """One sample of a signal (negative counts from the end)."""
    if index < 0:
        index += len(result.times)
    return float(result.signal_part(name, index, index + 1)[0])


def change(result: RunResult, name: str) -> float:
    """The signal's last sample less its first (a counter's total over the run)."""
    return value_at(result, name, -1) - value_at(result, name, 0)


def running_sum(values: np.ndarray, carried: float | None) -> np.ndarray:
    """numpy's cumsum of a part, the parts before it summed into `carried`: the additions of the
    whole signal's cumsum, in its order."""
    return np.cumsum(values) if carried is None else np.cumsum(np.concatenate(([carried], values)))[1:]


def extremes(result: RunResult, name: str, start: int = 0) -> tuple[float, float]:
    """Least and greatest value of a signal from sample `start` on."""
    lows, highs = [], []
    for first, stop in parts(start, len(result.times)):
        part = result.signal_part(name, first, stop)
        lows.append(float(np.min(part)))
        highs.append(float(np.max(part)))
    return min(lows), max(highs)
