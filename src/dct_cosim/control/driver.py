"""Drivers: pedals from time tables, or a driver who follows a speed trace (a drive cycle)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dct_cosim.control.tables import Table1D


class Driver:
    """Throttle (0..1) and wheel brake torque (N.m) versus time, piecewise linear between the
    scenario's breakpoints."""

    def __init__(self, throttle: Sequence[Sequence[float]], brake: Sequence[Sequence[float]] = ((0.0, 0.0),)) -> None:
        times, values = zip(*throttle, strict=True)
        self.throttle = Table1D(times, values, name="driver.throttle")
        times, values = zip(*brake, strict=True)
        self.brake = Table1D(times, values, name="driver.brake")

    def update(self, t: float, vehicle_speed: float = 0.0) -> tuple[float, float]:
        return min(max(self.throttle(t), 0.0), 1.0), max(self.brake(t), 0.0)


@dataclass
class FollowerGains:
    """How the speed-following driver drives (the [driver.follower] table of a scenario)."""

    acceleration: float = 0.25     # pedal per m/s2 of the trace's acceleration (feed-forward)
    speed: float = 0.005           # pedal per m/s of the trace's speed (road load feed-forward)
    kp: float = 0.3                # pedal per m/s of speed error
    ki: float = 0.1                # pedal per m of accumulated speed error
    brake_Nm: float = 2500.0       # wheel brake torque for a demand of -1 (full braking effort)
    preview_s: float = 0.5         # the driver looks this far ahead on the trace
    stop_brake_Nm: float = 800.0   # holding brake while the trace stands still


class SpeedFollower:
    """A driver who follows a speed trace: feed-forward from the trace's acceleration and speed
    `preview_s` ahead, plus a PI on the speed error, make one demand; above zero it is the
    throttle, below zero the brake (so the two never act together). The integral moves only
    while the demand is not saturated the way the error pushes it (anti-windup). While the trace
    stands still the driver holds the car on the brake; the TCU launches it when the pedal comes."""

    def __init__(self, time: np.ndarray, speed: np.ndarray, step: float, gains: FollowerGains | None = None) -> None:
        self.trace = Table1D(time, speed, name="cycle.speed")
        self.step = step
        self.gains = gains or FollowerGains()
        self.integral = 0.0

    def reference(self, t: float) -> tuple[float, float]:
        """Trace speed (m/s) and acceleration (m/s2, over one second) at time t."""
        return self.trace(t), self.trace(t + 0.5) - self.trace(t - 0.5)

    def update(self, t: float, vehicle_speed: float = 0.0) -> tuple[float, float]:
        g = self.gains
        target, acceleration = self.reference(t + g.preview_s)
        now = self.trace(t)
        if target < 0.05 and now < 0.05 and vehicle_speed < 0.5:
            self.integral = 0.0
            return 0.0, g.stop_brake_Nm
        error = now - vehicle_speed
        demand = g.acceleration * acceleration + g.speed * target + g.kp * error + g.ki * self.integral
        if -1.0 < demand < 1.0 or (demand >= 1.0) != (error > 0.0):
            self.integral += error * self.step
        if demand >= 0.0:
            return min(demand, 1.0), 0.0
        return 0.0, min(-demand, 1.0) * g.brake_Nm
