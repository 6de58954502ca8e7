"""Which gear the car should be in, and which gear to preselect on the idle shaft.

The schedule is a map of vehicle speed against the pedal (upshift and downshift lines with
hysteresis between them), adapted to the load: an upshift must leave the car able to keep
accelerating at the pedal it has (so a steady pedal on a grade does not hunt), kick-down skips
the minimum gear time, and protections come before all of it: no downshift that would turn
the engine past its limit, an upshift when the engine reaches its upshift speed (in every mode
if the wheels drive it past its limit), a downshift when it falls below its lowest drive speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration
from dct_cosim.control.shift_design import handover_time, inertia_time

KMH = 1 / 3.6
RAD_S_TO_RPM = 30 / math.pi
BRISK_ACCELERATION = 0.8  # m/s2


@dataclass
class Request:
    """A gear the schedule asks for, and why."""

    gear: int
    reason: str


class ShiftSchedule:
    """Desired gear and preselection from speeds, pedal, acceleration and the forced requests."""

    def __init__(self, calibration: Calibration, automatic: bool,
                 forced_shifts: list[tuple[float, int]] | None = None) -> None:
        self.cal = calibration
        self.automatic = automatic
        self.forced = sorted(forced_shifts or [])
        self.refusals: list[dict] = []

    # -- what the engine would do in another gear --------------------------------------
    def engine_speed_in(self, m, gear: int) -> float:
        return abs(m.output_shaft_speed * self.cal.overall_ratio(gear))

    def over_revs(self, m, gear: int) -> bool:
        return self.engine_speed_in(m, gear) > self.cal.schedule.max_downshift_speed

    def _effective_mass(self, gear: int) -> float:
        cal = self.cal
        return cal.drive_off.vehicle_mass + cal.engine_inertia * (cal.overall_ratio(gear) / cal.tire_radius) ** 2

    def reserve_allows(self, m, gear: int, new_gear: int) -> bool:
        """After the upshift, at the engine torque of now, could the car still accelerate by the
        reserve? The road load comes from the drive force and the acceleration of now, with the
        mass the TCU assumes; a car that accelerates briskly (a trailer or passengers would make
        that estimate wrong by their mass times the acceleration) may always shift up."""
        cal = self.cal
        if m.vehicle_acceleration > BRISK_ACCELERATION:
            return True
        torque = m.engine_torque_demand
        drive_now = torque * abs(cal.overall_ratio(gear)) / cal.tire_radius
        resistance = drive_now - self._effective_mass(gear) * m.vehicle_acceleration
        drive_new = torque * abs(cal.overall_ratio(new_gear)) / cal.tire_radius
        return (drive_new - resistance) / self._effective_mass(new_gear) >= cal.schedule.reserve_acceleration

    def asked_torque(self, m, throttle: float) -> float:
        """About the torque the pedal asks of the engine at its speed now (the pedal map as the
        engine controller knows it): where the engine torque is heading while the manifold fills."""
        cal = self.cal
        fraction = throttle if cal.pedal_map is None else cal.pedal_map(throttle)
        return max(fraction * cal.engine_full_load(m.engine_speed), m.engine_torque)

    def kickdown_time(self, m, throttle: float, gear: int, new_gear: int) -> float:
        """About how long a kick-down from `gear` to `new_gear` takes at full load: the inertia
        phase that flares the engine to the new gear's speed, then the handover that brings the
        wheels' torque from the pedal's torque in the old gear up to full load in the new gear
        (the two phases' own designed times)."""
        cal = self.cal
        target = self.engine_speed_in(m, new_gear)
        full_load = cal.engine_full_load(m.engine_speed)
        inertia = inertia_time(cal, "power_on_downshift", target - m.engine_speed, gear, full_load, target)
        handover = handover_time(cal, "power_on_downshift",
                                 max(self.asked_torque(m, throttle), 0.0) * abs(cal.overall_ratio(gear)),
                                 cal.engine_full_load(target) * abs(cal.overall_ratio(new_gear)))
        return inertia + handover

    # -- the desired gear ----------------------------------------------------------------
    def desired(self, t: float, m, throttle: float, gear: int, gear_since: float, braking: bool = False) -> Request:
        """The gear to be in now (the current one if none other is wanted). Kick-down and braking
        skip the minimum gear time (a car braked hard needs its downshifts one after the other);
        braking, the lines ask for no upshift (a lift-off before the brake is no cruise)."""
        cal, schedule = self.cal, self.cal.schedule
        if gear < 1:  # reverse and neutral are never shifted by the schedule
            return Request(gear, "")
        engine = m.engine_speed
        top = cal.top_gear
        # protections, in every mode
        if gear < top and engine > schedule.over_speed and m.engine_torque_demand <= cal.power_on_torque:
            return Request(gear + 1, "over-speed")  # the wheels drive the engine towards its limit
        request = self._forced(t, m, gear)
        if request is not None:
            return request
        if not self.automatic:
            return Request(gear, "")
        if gear < top and engine > schedule.upshift_speed:
            return Request(gear + 1, "rev limit")
        if gear > 1 and engine < schedule.min_drive_speed and not self.over_revs(m, gear - 1):
            return Request(gear - 1, "low engine speed")
        kickdown = throttle >= schedule.kickdown_throttle
        if t - gear_since < schedule.min_gear_time_s and not kickdown and not braking:
            return Request(gear, "")
        speed_kmh = abs(m.vehicle_speed) / KMH
        wanted = gear
        while wanted > 1 and speed_kmh < schedule.downshift_kmh[wanted](throttle) \
                and not self.over_revs(m, wanted - 1) \
                and not (kickdown and (self.engine_speed_in(m, wanted - 1) > schedule.kickdown_max_speed
                                       or self.kickdown_time(m, throttle, gear, wanted - 1) > schedule.kickdown_max_s)):
            wanted -= 1
        if wanted < gear:
            return Request(wanted, "kick-down" if kickdown else "schedule")
        while wanted < top and speed_kmh > schedule.upshift_kmh[wanted](throttle) and not braking:
            if throttle > 0.1 and not self.reserve_allows(m, gear, wanted + 1):
                break
            wanted += 1
        return Request(wanted, "schedule" if wanted != gear else "")

    def gear_for(self, m, throttle: float) -> int:
        """The forward gear the shift lines give the car's speed at `throttle` (from 1st up, as if
        no gear were engaged), never one that would turn the engine past its downshift limit."""
        speed_kmh = abs(m.vehicle_speed) / KMH
        gear = 1
        while gear < self.cal.top_gear and (speed_kmh > self.cal.schedule.upshift_kmh[gear](throttle)
                                            or self.over_revs(m, gear)):
            gear += 1
        return gear

    def _forced(self, t: float, m, gear: int) -> Request | None:
        """The scenario's [[shift]] requests, checked against the engine limit: one that would
        over-rev the engine is refused and said so."""
        while self.forced and t >= self.forced[0][0]:
            time_s, to_gear = self.forced[0]
            if to_gear == gear:
                self.forced.pop(0)
                continue
            if to_gear < gear and self.over_revs(m, to_gear):
                self.forced.pop(0)
                rpm = self.engine_speed_in(m, to_gear) * RAD_S_TO_RPM
                limit = self.cal.schedule.max_downshift_speed * RAD_S_TO_RPM
                self.refusals.append({"time_s": t, "from_gear": gear, "to_gear": to_gear,
                                      "reason": f"the {gear}-{to_gear} downshift requested at t={time_s:.3f} s would "
                                                f"turn the engine at {rpm:.0f} rpm (highest allowed {limit:.0f} rpm)"})
                continue
            return Request(to_gear, "forced")
        return None

    def forced_done(self, to_gear: int) -> None:
        """A forced request has been reached (its shift completed)."""
        if self.forced and self.forced[0][1] == to_gear:
            self.forced.pop(0)

    # -- the idle shaft ---------------------------------------------------------------------
    def preselect(self, m: Measurements, brake: float, gear: int, preselected: int) -> int:
        """The neighbour gear the car is heading for, by its acceleration and the pedal; never one
        that would spin the idle shaft too fast; the present choice is kept when undecided."""
        cal, schedule = self.cal, self.cal.schedule
        if gear < 1:
            return 0
        up = gear + 1 if gear < cal.top_gear else None
        down = gear - 1 if gear > 1 else None
        allowed = [g for g in (up, down) if g is not None
                   and self.engine_speed_in(m, g) <= schedule.preselect_max_speed]
        if not allowed:
            return 0
        if len(allowed) == 1:
            return allowed[0]
        acceleration = m.vehicle_acceleration
        if brake > 0.0 or acceleration < -schedule.preselect_acceleration:
            return allowed[1]  # (down: both are allowed)
        if acceleration > schedule.preselect_acceleration:
            return allowed[0]
        return preselected if preselected in allowed else allowed[0]
