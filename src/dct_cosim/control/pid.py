"""A discrete PID controller with output limits, anti-windup and a filtered derivative."""

from __future__ import annotations

import math


class PID:
    """u = Kp e + Ki integral(e) + Kd de/dt (first-order filtered), clamped to [out_min, out_max].

    The integral only moves while the output is not saturated in the direction the error
    pushes it (conditional integration), so that it never winds up against a limit. The
    derivative acts on the error through a first-order filter with time constant
    `derivative_filter_s`. `update` is meant to be called every `sample_time` seconds.
    """

    def __init__(self, kp: float, ki: float, kd: float, sample_time: float,
                 out_min: float = -math.inf, out_max: float = math.inf,
                 derivative_filter_s: float = 0.01, integral_start: float = 0.0) -> None:
        if sample_time <= 0:
            raise ValueError("sample_time must be positive")
        if out_min > out_max:
            raise ValueError("out_min must not exceed out_max")
        self.kp, self.ki, self.kd = kp, ki, kd
        self.sample_time = sample_time
        self.out_min, self.out_max = out_min, out_max
        self.derivative_filter_s = derivative_filter_s
        self.integral = integral_start
        self.derivative = 0.0
        self._previous_error: float | None = None
        self.output = 0.0

    @classmethod
    def from_gains(cls, gains: dict, sample_time: float, out_min: float, out_max: float) -> PID:
        """A PID from a calibration's gains table (kp, ki, kd, optional derivative_filter_s)."""
        return cls(gains["kp"], gains["ki"], gains["kd"], sample_time, out_min, out_max,
                   derivative_filter_s=gains.get("derivative_filter_s", 0.01))

    def reset(self, integral: float = 0.0) -> None:
        """Forget the history; start the integral at `integral`."""
        self.integral = integral
        self.derivative = 0.0
        self._previous_error = None

    def update(self, error: float, feed_forward: float = 0.0) -> float:
        """One sample: returns the clamped output (feed-forward added before the clamp)."""
        dt = self.sample_time
        if self._previous_error is not None and self.kd != 0.0:
            raw = (error - self._previous_error) / dt
            alpha = dt / (self.derivative_filter_s + dt)
            self.derivative += alpha * (raw - self.derivative)
        self._previous_error = error
        unclamped = feed_forward + self.kp * error + self.ki * self.integral + self.kd * self.derivative
        pushing_up = error > 0.0
        saturated = (unclamped >= self.out_max and pushing_up) or (unclamped <= self.out_min and not pushing_up)
        if not saturated:
            self.integral += error * dt
            unclamped = feed_forward + self.kp * error + self.ki * self.integral + self.kd * self.derivative
        self.output = min(max(unclamped, self.out_min), self.out_max)
        return self.output
