"""Calibration look-up tables, and the half-cosine profile the TCU's designed paths follow."""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence

import numpy as np


def half_cosine(x: float) -> float:
    """Smooth step from 0 to 1 over x in [0, 1] (zero slope at both ends), held outside."""
    x = min(max(x, 0.0), 1.0)
    return 0.5 * (1.0 - math.cos(math.pi * x))


class Table1D:
    """Piecewise-linear table y(x), held constant outside its breakpoints."""

    def __init__(self, x: Sequence[float], y: Sequence[float], name: str = "table") -> None:
        self.x = np.asarray(x, dtype=float)
        self.y = np.asarray(y, dtype=float)
        if self.x.ndim != 1 or self.x.shape != self.y.shape or len(self.x) < 1:
            raise ValueError(f"{name}: x and y must be equal-length lists of numbers")
        if np.any(np.diff(self.x) <= 0):
            raise ValueError(f"{name}: breakpoints must increase strictly")
        self.name = name
        self._xs = [float(v) for v in self.x]
        self._ys = [float(v) for v in self.y]

    def __call__(self, x: float) -> float:
        xs, ys = self._xs, self._ys
        if x <= xs[0]:
            return ys[0]
        if x >= xs[-1]:
            return ys[-1]
        # bisection on Python floats: a calibration table or an 1800-point drive cycle alike,
        # without numpy's per-call overhead
        i = bisect_right(xs, x)
        f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
        return ys[i - 1] + f * (ys[i] - ys[i - 1])

    @property
    def end(self) -> float:
        """Last breakpoint."""
        return self._xs[-1]
