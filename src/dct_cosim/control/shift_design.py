"""The designed times and the type of a shift: how long an inertia phase and a handover take for
the jerk target, and which power-type sequence a shift of given gears and engine torque takes
(the phases themselves are in shifts.py; the schedule uses these times to plan)."""

from __future__ import annotations

import math

from dct_cosim.control.calibration import Calibration, ShiftKind

# a phase that would end its shift later than the shift's time budget may move the wheels' torque
# faster, up to this many times the jerk target
JERK_HEADROOM = 1.3


def shift_type(from_gear: int, to_gear: int, engine_torque: float, power_on_torque: float) -> ShiftKind:
    """The power type of a shift: power-on when the engine drives (above `power_on_torque`)."""
    power_on = engine_torque > power_on_torque
    if to_gear > from_gear:
        return "power_on_upshift" if power_on else "power_off_upshift"
    return "power_on_downshift" if power_on else "power_off_downshift"


def inertia_time(cal: Calibration, kind: ShiftKind, gap: float, carrier_gear: int, engine_torque: float,
                 target_speed: float, jerk: float | None = None) -> float:
    """The designed time of an inertia phase that changes the engine speed by `gap` (rad/s) with
    the clutch of `carrier_gear` carrying: the calibration's, stretched where the inertia torque
    the car would feel would change faster than the jerk target (or `jerk`), and in a power-on
    downshift where the engine, at `engine_torque` from the pedal, has too little spare torque to
    flare."""
    shift = cal.shifts[kind]
    duration = shift.inertia_s
    # the jerk target as a rate of the clutch torque (N.m/s at the carrier's shaft)
    jerk = cal.jerk_target if jerk is None else jerk
    torque_rate = jerk * cal.tire_radius * cal.drive_off.vehicle_mass / abs(cal.overall_ratio(carrier_gear))
    if kind == "power_on_upshift":
        # the engine's torque cut takes the inertia torque up to `torque_reduction` of its torque;
        # the rest is felt. Of a half cosine's inertia torque A sin(pi t/T), the part above the cut C
        # changes at most at (pi/T) sqrt(A^2 - C^2), A = Je |gap| pi / (2T): stretched until that
        # keeps the jerk target
        cut = shift.torque_reduction * max(engine_torque, 0.0)
        for _ in range(200):
            peak = cal.engine_inertia * abs(gap) * math.pi / (2.0 * duration)
            if peak <= cut or math.pi / duration * math.sqrt(peak * peak - cut * cut) <= torque_rate:
                break
            duration *= 1.02
    else:
        felt = 1.0 - shift.engine_assist if kind.endswith("downshift") else 1.0  # the engine's share is not felt
        # peak jerk of a half-cosine speed change: Je |gap| pi^2 / (2 T^2) * ratio / (r m)
        duration = max(duration, math.pi * math.sqrt(felt * cal.engine_inertia * abs(gap) / (2.0 * torque_rate)))
        if kind.endswith("downshift"):
            # the engine gives its share only as far as its full load leaves room above the pedal's
            # torque (a kick-down's, at full load, none): the rest is felt too
            room = max(cal.engine_full_load(target_speed) - max(engine_torque, 0.0), 0.0)
            for _ in range(200):
                peak = cal.engine_inertia * abs(gap) * math.pi / (2.0 * duration)
                given = min(shift.engine_assist * peak, room)
                if given >= shift.engine_assist * peak or (peak - given) * math.pi / duration <= torque_rate:
                    break
                duration *= 1.02
    if kind == "power_on_downshift":
        # what the engine can give beyond the share the off-going clutch keeps on the wheels
        spare = cal.engine_full_load(target_speed) - shift.min_drive_share * max(engine_torque, 0.0)
        duration = max(duration, 0.5 * math.pi * abs(gap) * cal.engine_inertia / max(spare, 1.0))
    return duration


def budgeted(designed: float, budget: float, quickest: float) -> float:
    """A phase's time within the shift's `budget` (s left): the `designed` time where it fits, else
    the budget, but no shorter than `quickest` (the phase at the jerk headroom)."""
    return min(designed, max(budget, quickest))


def handover_time(cal: Calibration, kind: ShiftKind, wheel_torque_before: float, wheel_torque_after: float) -> float:
    """The time of a handover that moves the wheels' torque (N.m) from `before` to `after` along a
    half cosine whose peak jerk stays at the jerk target (at least the calibration's time)."""
    step = abs(wheel_torque_after - wheel_torque_before) / (cal.tire_radius * cal.drive_off.vehicle_mass)
    return max(cal.shifts[kind].handover_s, 0.5 * math.pi * step / cal.jerk_target)
