"""The driver: throttle and brake as functions of time from the scenario."""

from __future__ import annotations

from collections.abc import Sequence

from dct_cosim.control.tables import Table1D


class Driver:
    """Throttle (0..1) and wheel brake torque (N.m) versus time, piecewise linear between the
    scenario's breakpoints."""

    def __init__(self, throttle: Sequence[Sequence[float]], brake: Sequence[Sequence[float]] = ((0.0, 0.0),)) -> None:
        times, values = zip(*throttle, strict=True)
        self.throttle = Table1D(times, values, name="driver.throttle")
        times, values = zip(*brake, strict=True)
        self.brake = Table1D(times, values, name="driver.brake")

    def update(self, t: float) -> tuple[float, float]:
        return min(max(self.throttle(t), 0.0), 1.0), max(self.brake(t), 0.0)
