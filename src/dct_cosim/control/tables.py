"""Calibration look-up tables, their sampling at a run's steps, and the half-cosine profile the
TCU's designed paths follow."""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def half_cosine(x: float) -> float:
    """Smooth step from 0 to 1 over x in [0, 1] (zero slope at both ends), held outside."""
    x = min(max(x, 0.0), 1.0)
    return 0.5 * (1.0 - math.cos(math.pi * x))


def interpolate(xs: list[float], ys: list[float], x: float) -> float:
    """y(x) on the breakpoints `xs` (increasing strictly) and values `ys`, linear between them and
    held outside: bisection on Python floats, a calibration table or an 1800-point drive cycle
    alike, without numpy's per-call overhead."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x)
    f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
    return ys[i - 1] + f * (ys[i] - ys[i - 1])


class Table1D:
    """Piecewise-linear table y(x), held constant outside its breakpoints."""

    def __init__(self, x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray, name: str = "table") -> None:
        self.x = np.asarray(x, dtype=float)
        self.y = np.asarray(y, dtype=float)
        if self.x.ndim != 1 or self.x.shape != self.y.shape or len(self.x) < 1:
            raise ValueError(f"{name}: x and y must be equal-length lists of numbers")
        if np.any(np.diff(self.x) <= 0):
            raise ValueError(f"{name}: breakpoints must increase strictly")
        self.name = name
        self._xs = [float(v) for v in self.x]
        self._ys = [float(v) for v in self.y]

    def __reduce__(self) -> tuple[Any, ...]:  # (copies and pickles of the compiled class: copying.py)
        return (Table1D, (self._xs, self._ys, self.name))

    def __call__(self, x: float) -> float:
        return interpolate(self._xs, self._ys, x)

    def sample(self, x: np.ndarray) -> np.ndarray:
        """The table at every point of `x` in one vectorised evaluation: the same numbers, bit for
        bit, as calling it at each point."""
        x = np.asarray(x, dtype=float)
        xs, ys = self.x, self.y
        if len(xs) == 1:
            return np.full(x.shape, ys[0])
        i = np.clip(np.searchsorted(xs, x, side="right"), 1, len(xs) - 1)
        f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
        between = ys[i - 1] + f * (ys[i] - ys[i - 1])
        return np.where(x <= xs[0], ys[0], np.where(x >= xs[-1], ys[-1], between))

    @property
    def end(self) -> float:
        """Last breakpoint."""
        return self._xs[-1]


class Table2D:
    """Bilinear table z(u1, u2) on a grid, held at its edges, as `DCT.Tables.Table2D` has it."""

    def __init__(self, knots_1: Sequence[float], knots_2: Sequence[float], values: Sequence[Sequence[float]],
                 name: str = "table") -> None:
        self.rows = [Table1D(knots_2, row, name=name) for row in values]
        self.knots_1 = [float(v) for v in knots_1]
        if len(self.rows) != len(self.knots_1) or not self.rows:
            raise ValueError(f"{name}: one row of values per knot of the first input")
        if any(b <= a for a, b in zip(self.knots_1, self.knots_1[1:], strict=False)):
            raise ValueError(f"{name}: breakpoints must increase strictly")
        self.name = name

    @classmethod
    def from_parameters(cls, parameters: dict[str, float], prefix: str) -> Table2D:
        """The table a model's flattened parameters hold (`prefix.knots_1[i]`, `prefix.knots_2[j]`,
        `prefix.values[i,j]`)."""
        def knots(name: str) -> list[float]:
            # a flattened array's elements are name[1] .. name[n]: looked up, not searched for among
            # the model's some 1 200 parameters
            values: list[float] = []
            while f"{name}[{len(values) + 1}]" in parameters:
                values.append(parameters[f"{name}[{len(values) + 1}]"])
            return values
        knots_1, knots_2 = knots(f"{prefix}.knots_1"), knots(f"{prefix}.knots_2")
        values = [[parameters[f"{prefix}.values[{i},{j}]"] for j in range(1, len(knots_2) + 1)]
                  for i in range(1, len(knots_1) + 1)]
        return cls(knots_1, knots_2, values, name=prefix)

    def __call__(self, u1: float, u2: float) -> float:
        return interpolate(self.knots_1, [row(u2) for row in self.rows], u1)

    def __reduce__(self) -> tuple[Any, ...]:  # (copies and pickles of the compiled class: copying.py)
        return (Table2D, (self.knots_1, self.rows[0]._xs, [row._ys for row in self.rows], self.name))


class StepSampler:
    """A function of time read at a run's steps, t = k * step: evaluated for a block of steps at
    once (one vectorised call in place of a table bisection at every step, a drive cycle's speed
    follower doing several a step) and read back by t. A time
    off that grid is evaluated on its own; the numbers are the same either way.

    `function` maps an array of times to a tuple of arrays; a call returns the tuple of values at t.
    """

    def __init__(self, function: Callable[[np.ndarray], tuple[np.ndarray, ...]], step: float,
                 block: int = 1000) -> None:
        if not step > 0.0 or block < 1:
            raise ValueError("a step sampler needs a positive step and block")
        self.function, self.step, self.block = function, step, block
        self._first = 0
        self._k = -1  # the step read last
        self._values: list[tuple[float, ...]] = []

    def __call__(self, t: float) -> tuple[float, ...]:
        k = self._k + 1  # a run reads step after step
        if k * self.step != t:
            k = round(t / self.step)
            if k * self.step != t:  # off the grid
                return tuple(float(column[0]) for column in self.function(np.array([t])))
        self._k = k
        index = k - self._first
        if not 0 <= index < len(self._values):
            # the block from k on: the times as the run computes them, k * step
            self._first, index = k, 0
            columns = self.function(np.arange(k, k + self.block) * self.step)
            self._values = list(zip(*(column.tolist() for column in columns), strict=True))
        return self._values[index]
