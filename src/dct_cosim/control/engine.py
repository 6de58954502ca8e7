"""The engine controller's driveability functions, between the driver's pedal and the engine: what
a production engine control unit does to the torque the pedal asks for before the engine makes it.

- Tip-in and tip-out shaping: the torque request follows the pedal along a first-order lag whose
  rate is limited so that, in the gear that drives the wheels, their torque changes no faster
  than the jerk target allows (in 1st slower than in 6th). While no clutch holds the engine to
  the wheels (standstill, creep, a launch's slip) the pedal passes straight on: the clutch, not
  the engine, sets the wheels' torque then.
- Anti-jerk: while the car is driven in gear through a locked clutch, a torque correction
  against the difference between the engine's speed and the wheels' speed in that gear damps the
  driveline's shuffle mode (its 2-8 Hz oscillation), as an active damper across the shafts.

The request reaches the plant as its `throttle` input: the pedal map is torque-based (the
throttle is the fraction of the way from drag to full-load torque), so the shaping of the
throttle is the shaping of the torque.
"""

from __future__ import annotations

from dct_cosim.control.calibration import Calibration


class EngineController:
    """Pedal -> throttle command, one sample a communication step (`update`)."""

    def __init__(self, calibration: Calibration, step: float) -> None:
        self.cal = calibration.driveability
        self.step = step
        self.throttle = 0.0
        # N.m/s at the engine for a jerk of 1 m/s3 at the wheels, over the gear's ratio
        self.rate_per_ratio = calibration.tire_radius * calibration.drive_off.vehicle_mass

    def update(self, pedal: float, m, tcu) -> float:
        """The throttle for the next step from the driver's `pedal`, the measurements `m` and the
        state of the transmission controller `tcu` (which gear drives, whether its clutch holds)."""
        cal, dt = self.cal, self.step
        gear = tcu.driving_gear()
        if gear == 0:  # nothing holds the engine to the wheels: the pedal goes straight through
            self.throttle = pedal
            return pedal
        span = max(tcu.cal.engine_full_load(m.engine_speed), 1.0)  # N.m per unit of throttle (about)
        rate = cal.jerk_target * self.rate_per_ratio / abs(tcu.cal.overall_ratio(gear)) / span
        change = (pedal - self.throttle) * dt / (cal.lag_s + dt)
        self.throttle += min(max(change, -rate * dt), rate * dt)
        command = self.throttle
        if tcu.shift is None:
            ahead = m.engine_speed - m.wheel_speed * tcu.cal.overall_ratio(gear)
            correction = min(max(cal.anti_jerk_gain * ahead, -cal.anti_jerk_limit), cal.anti_jerk_limit)
            command -= correction / span
        return min(max(command, 0.0), 1.0)
