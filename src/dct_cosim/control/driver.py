"""The driver: throttle (and road grade) as functions of time from the scenario."""

from __future__ import annotations

from collections.abc import Sequence

from dct_cosim.control.tables import Table1D


class Driver:
    """Throttle versus time, piecewise linear between the scenario's breakpoints."""

    def __init__(self, throttle: Sequence[Sequence[float]]) -> None:
        times, values = zip(*throttle, strict=True)
        self.throttle = Table1D(times, values, name="driver.throttle")

    def update(self, t: float) -> float:
        return min(max(self.throttle(t), 0.0), 1.0)
