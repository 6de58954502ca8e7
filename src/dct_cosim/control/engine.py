"""The engine controller's driveability functions, between the driver's pedal and the engine: what
a production engine control unit does to the torque the pedal asks for before the engine makes it.

- Tip-in and tip-out shaping: the torque request follows the pedal along a first-order lag whose
  rate is limited so that, in the gear that drives the wheels, their torque changes no faster
  than the jerk target allows (in 1st slower than in 6th). While no clutch holds the engine to
  the wheels (standstill, creep, a launch's slip) the pedal passes straight on: the clutch, not
  the engine, sets the wheels' torque then.
- Anti-jerk: while the car is driven in gear through a locked clutch, a torque reduction against
  the engine's speed running ahead of the wheels' speed in that gear damps the driveline's
  shuffle mode (its 2-8 Hz oscillation), as an active damper across the shafts. It acts through
  the spark (the plant's `engine_torque_max`), the engine's fast path: through the throttle it
  would come a manifold filling and an induction later, a quarter period and more behind the
  oscillation it is meant to damp. Spark retard only takes torque off, so the damper acts on the
  half-swings in which the engine runs ahead.

The request reaches the plant as its `throttle` input: the pedal map is torque-based (the
throttle is the fraction of the way from drag to full-load torque), and the controller knows it
(the calibration's `pedal_map`), so its torque rates become throttle rates through the map's
local slope.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from typing import NamedTuple

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration
from dct_cosim.control.phase import NO_TORQUE_LIMIT, TcuReport


class EngineCommand(NamedTuple):
    """What the engine controller asks of the engine for the next step."""

    throttle: float      # 0..1: the air path
    torque_max: float    # N.m: the spark path's limit (NO_TORQUE_LIMIT: none)


class EngineController:
    """Pedal -> engine command (throttle, spark limit), one sample a communication step (`update`)."""

    def __init__(self, calibration: Calibration, step: float, throttle: float = 0.0) -> None:
        self.cal = calibration.driveability
        self.step = step
        self.throttle = throttle  # where the request starts: the pedal of a settled start
        self.correction = 0.0  # N.m: the anti-jerk torque taken off the request
        self.ratios = {gear: calibration.overall_ratio(gear) for gear in calibration.gear_ratios}
        # N.m/s at the engine for the jerk target at the wheels in each gear
        self.torque_rates = {gear: self.cal.jerk_target * calibration.tire_radius * calibration.drive_off.vehicle_mass
                             / abs(ratio) for gear, ratio in self.ratios.items()}
        table = calibration.pedal_map
        self.pedal_knots = None if table is None else ([float(v) for v in table.x], [float(v) for v in table.y])

    def slope(self, rising: bool) -> float:
        """How much of the torque span one unit of throttle moves from where the throttle is now,
        the way it goes (the pedal map is steep at its low end: a rate in throttle there is a
        faster one in torque)."""
        if self.pedal_knots is None:
            return 1.0
        x, y = self.pedal_knots
        k = (bisect_right(x, self.throttle) if rising else bisect_left(x, self.throttle)) - 1
        k = min(max(k, 0), len(x) - 2)
        return max((y[k + 1] - y[k]) / (x[k + 1] - x[k]), 0.05)

    def update(self, pedal: float, m: Measurements, report: TcuReport) -> EngineCommand:
        """The command for the next step from the driver's `pedal`, the measurements `m` and the
        state of the transmission controller `report` (which gear drives, whether its clutch holds)."""
        cal, dt = self.cal, self.step
        gear = report.driving_gear()
        if gear == 0:  # nothing holds the engine to the wheels: the pedal goes straight through
            self.throttle, self.correction = pedal, 0.0
            return EngineCommand(pedal, NO_TORQUE_LIMIT)
        span = max(report.cal.engine_full_load(m.engine_speed), 1.0)  # N.m per unit of throttle (about)
        change = (pedal - self.throttle) * dt / (cal.lag_s + dt)
        torque_rate = self.torque_rates[gear]  # N.m/s
        slope = self.slope(change > 0)
        rate = torque_rate / (span * slope)
        self.throttle += min(max(change, -rate * dt), rate * dt)
        if report.shift is None:  # anti-jerk, in gear: against the engine running ahead of the wheels
            ahead = m.engine_speed - m.wheel_speed * self.ratios[gear]
            self.correction = min(max(cal.anti_jerk_gain * ahead, 0.0), cal.anti_jerk_limit)
        else:  # in a shift it fades out at the shaping's rate, not in a step
            self.correction = max(self.correction - torque_rate * dt, 0.0)
        # the limit is set from the torque the engine reports it makes from its charge
        torque_max = m.engine_torque_demand - self.correction if self.correction > 0.0 else NO_TORQUE_LIMIT
        return EngineCommand(min(max(self.throttle, 0.0), 1.0), torque_max)
