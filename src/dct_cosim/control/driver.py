"""Drivers: pedals from time tables, or a driver who follows a speed trace (a drive cycle); and
the driver block, the driver with the road under the car, as the controller and the plant see it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dct_cosim.control.tables import StepSampler, Table1D
from dct_cosim.copying import by_fields


class Driver:
    """Throttle (0..1) and wheel brake torque (N.m) versus time, piecewise linear between the
    scenario's breakpoints (read a block of `step`s at a time)."""

    def __init__(self, throttle: Sequence[Sequence[float]], brake: Sequence[Sequence[float]], step: float) -> None:
        times, values = zip(*throttle, strict=True)
        self.throttle = Table1D(times, values, name="driver.throttle")
        times, values = zip(*brake, strict=True)
        self.brake = Table1D(times, values, name="driver.brake")
        self._pedals = StepSampler(self.pedals, step)

    def pedals(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Throttle and brake torque at each of `times`."""
        return (np.minimum(np.maximum(self.throttle.sample(times), 0.0), 1.0),
                np.maximum(self.brake.sample(times), 0.0))

    def update(self, t: float, vehicle_speed: float = 0.0) -> tuple[float, float]:
        throttle, brake = self._pedals(t)
        return throttle, brake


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

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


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
        self._references = StepSampler(self.references, step)

    def references(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At each of `times`: the trace speed (m/s) and acceleration (m/s2, over one second)
        `preview_s` ahead, and the trace speed then."""
        ahead = times + self.gains.preview_s
        return (self.trace.sample(ahead), self.trace.sample(ahead + 0.5) - self.trace.sample(ahead - 0.5),
                self.trace.sample(times))

    def update(self, t: float, vehicle_speed: float = 0.0) -> tuple[float, float]:
        g = self.gains
        target, acceleration, now = self._references(t)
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


@dataclass(init=False, slots=True)
class DriverOutputs:
    """What the driver block gives each step: the pedals and the road under the car."""

    accelerator_pedal: float = 0.0   # 0..1
    driver_brake_torque: float = 0.0  # N.m at the wheels, what the driver brakes with
    grade: float = 0.0               # rise over run, the road where the car is (to the plant and the TCU)

    def __init__(self, accelerator_pedal: float = 0.0, driver_brake_torque: float = 0.0, grade: float = 0.0) -> None:
        # written out, not generated: mypyc compiles it (a dataclass's own __init__ runs interpreted)
        self.accelerator_pedal = accelerator_pedal
        self.driver_brake_torque = driver_brake_torque
        self.grade = grade


class DriverBlock:
    """A driver (pedal tables or a speed follower) and the road's grade over time, as one block:
    the vehicle speed in, `DriverOutputs` out."""

    def __init__(self, driver: Driver | SpeedFollower, grade: Table1D) -> None:
        self.driver = driver
        self.grade = grade

    def step(self, t: float, vehicle_speed: float = 0.0) -> DriverOutputs:
        """The pedals and the grade at `t`, the car at `vehicle_speed` (m/s)."""
        pedal, brake = self.driver.update(t, vehicle_speed)
        return DriverOutputs(pedal, brake, self.grade(t))
