"""The shift phases: a torque phase (the load handed from the off-going to the on-coming clutch)
and an inertia phase (the engine brought to the new gear's speed), in the order each shift type
needs:

    power_on_upshift     torque phase, inertia phase        the on-coming clutch pulls the engine down
    power_off_downshift  torque phase, inertia phase        the on-coming clutch (and the engine) pull it up
    power_on_downshift   inertia phase, handover            the off-going clutch lets the engine flare up
    power_off_upshift    inertia phase, handover            the off-going clutch lets the engine fall

In the first two the on-coming clutch can take the load at once: its slip already has the sign
of the torque it must carry. In the last two it cannot until the engine has crossed the new
gear's speed, so the inertia phase comes first and the handover follows at synchronism.

Each phase is a class with `enter` (what it remembers) and `update` (what it commands; it
returns NEXT or DONE when its exit condition holds). The controller (tcu.py) owns the state
they act on and the table of transitions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dct_cosim.control.calibration import Calibration
from dct_cosim.control.pid import PID
from dct_cosim.control.tables import half_cosine

NEXT, DONE = "next", "done"
SLIP_CLOSING_S = 0.05  # s: a handover pulls the engine onto the on-coming shaft this fast
HANDOVER_MARGIN = 1.1  # a power-on handover ends with the on-coming clutch this far over the engine torque
# a power-on downshift's handover that would end the shift later than a kick-down should take
# (`kickdown_max_s`) may move the wheels' torque faster, up to this many times the jerk target
HANDOVER_JERK_HEADROOM = 1.3

# the phases of each shift type, in order
SEQUENCES = {
    "power_on_upshift": ("torque_phase", "inertia_phase"),
    "power_off_downshift": ("torque_phase", "inertia_phase"),
    "power_on_downshift": ("inertia_phase", "handover"),
    "power_off_upshift": ("inertia_phase", "handover"),
}


def shift_type(from_gear: int, to_gear: int, engine_torque: float, power_on_torque: float) -> str:
    power = "power_on" if engine_torque > power_on_torque else "power_off"
    return f"{power}_{'upshift' if to_gear > from_gear else 'downshift'}"


def inertia_time(cal: Calibration, kind: str, gap: float, carrier_gear: int, engine_torque: float,
                 target_speed: float) -> float:
    """The designed time of an inertia phase that changes the engine speed by `gap` (rad/s) with
    the clutch of `carrier_gear` carrying: the calibration's, stretched where the inertia torque
    the car would feel would change faster than the jerk target, and in a power-on downshift
    where the engine, at `engine_torque` from the pedal, has too little spare torque to flare."""
    shift = cal.shifts[kind]
    duration = shift.inertia_s
    if kind != "power_on_upshift":  # there the engine's torque cut takes the inertia torque
        ratio = abs(cal.overall_ratio(carrier_gear))
        felt = 1.0 - shift.engine_assist if kind.endswith("downshift") else 1.0  # the engine's share is not felt
        # peak jerk of a half-cosine speed change: Je |gap| pi^2 / (2 T^2) * ratio / (r m)
        duration = max(duration, math.pi * math.sqrt(
            felt * cal.engine_inertia * abs(gap) * ratio
            / (2.0 * cal.tire_radius * cal.drive_off.vehicle_mass * cal.jerk_target)))
    if kind == "power_on_downshift":
        # what the engine can give beyond the share the off-going clutch keeps on the wheels
        spare = cal.engine_full_load(target_speed) - shift.min_drive_share * max(engine_torque, 0.0)
        duration = max(duration, 0.5 * math.pi * abs(gap) * cal.engine_inertia / max(spare, 1.0))
    return duration


def handover_time(cal: Calibration, kind: str, wheel_torque_before: float, wheel_torque_after: float) -> float:
    """The time of a handover that moves the wheels' torque (N.m) from `before` to `after` along a
    half cosine whose peak jerk stays at the jerk target (at least the calibration's time)."""
    step = abs(wheel_torque_after - wheel_torque_before) / (cal.tire_radius * cal.drive_off.vehicle_mass)
    return max(cal.shifts[kind].handover_s, 0.5 * math.pi * step / cal.jerk_target)


@dataclass
class ShiftRecord:
    """Timing of one shift, filled in as it happens (its quality comes from the time series)."""

    from_gear: int
    to_gear: int
    start_s: float
    kind: str
    phases: list[tuple[str, float]] = field(default_factory=list)   # (phase, start time)
    end_s: float | None = None
    outcome: str | None = None          # completed, redirected (a new request took over), aborted
    reason: str = ""                    # what asked for it: schedule, kick-down, forced, rev limit, ...
    conversions: list[dict] = field(default_factory=list)  # power-on <-> power-off turns, with their times
    turned: bool = False                # turned round: begun by a change of mind, or a power turn

    @property
    def upshift(self) -> bool:
        return self.to_gear > self.from_gear

    def phase_time(self, name: str) -> float | None:
        """How long the phase `name` lasted (None if it never began or is under way)."""
        for k, (phase, start) in enumerate(self.phases):
            if phase == name:
                end = self.phases[k + 1][1] if k + 1 < len(self.phases) else self.end_s
                return None if end is None else end - start
        return None

    def summary(self) -> dict:
        torque = self.phase_time("torque_phase")
        if torque is None:
            torque = self.phase_time("handover")
        return {
            "from_gear": self.from_gear,
            "to_gear": self.to_gear,
            "kind": self.kind,
            "direction": "up" if self.upshift else "down",
            "power": "on" if self.kind.startswith("power_on") else "off",
            "skip": abs(self.to_gear - self.from_gear) > 1,
            "reason": self.reason,
            "start_s": self.start_s,
            "phases": [{"phase": name, "start_s": start} for name, start in self.phases],
            "torque_phase_s": torque,
            "inertia_phase_s": self.phase_time("inertia_phase"),
            "end_s": self.end_s,
            "duration_s": (self.end_s - self.start_s) if self.end_s is not None else None,
            "completed": self.outcome == "completed",
            "outcome": self.outcome or "under way",
            "conversions": self.conversions,
        }


class TorquePhase:
    """Torque phase before the inertia phase (power-on upshift, power-off downshift): both
    clutches follow feed-forward tables of |engine torque| (Fig. 4), the off-going one blended
    down from its clamp over the first 50 ms; it ends when the off-going clutch breaks away or
    has been released."""

    name = "torque_phase"

    BLEND_S = 0.05  # the off-going clutch comes down from its clamp to the table over this time

    def enter(self, tcu, t: float, m) -> None:
        self.start = t
        self.clamp = tcu.capacity[tcu.off_going]

    def update(self, tcu, t: float, m) -> str | None:
        shift = tcu.shift_calibration
        tau = t - self.start
        reference = tcu.reference_torque(m)
        off, on = tcu.off_going, tcu.on_coming
        table = reference * shift.off_going_torque(tau)
        # from the clamp, not in a step: a driveline still ringing may carry more than the table's start
        tcu.capacity[off] = table + max(self.clamp - table, 0.0) * max(0.0, 1.0 - tau / self.BLEND_S)
        tcu.capacity[on] = reference * shift.on_coming_torque(tau)
        slipping = abs(tcu.slip(m, off)) > tcu.cal.clutch.slip_detect
        released = tau >= shift.off_going_torque.end and tcu.capacity[off] <= 0.0
        return NEXT if slipping or released or tau > shift.torque_phase_timeout_s else None


class InertiaPhase:
    """The engine speed follows a designed path (a half cosine in time) from where it is to the
    on-coming shaft's speed, a `speed_margin` past it so that the slip closes. One clutch, the
    carrier, does it:

    - the on-coming clutch after a torque phase (power-on upshift: Eq. (36) in speed form,
      the ratio error of the paper times the output speed; power-off downshift);
    - the off-going clutch before the handover (power-on downshift, power-off upshift).

    Its capacity is the torque that must come off the engine, u = Te - Je*dw_designed + PID(we -
    w_designed), by the sign of its slip. What the carrier cannot give (a capacity would have to
    be negative) the engine gives through a torque request, or, in a power-off upshift, the
    on-coming clutch. The engine helps: in a power-on upshift it is cut (spark retard) by the
    inertia torque, up to `torque_reduction` of its torque, so that the output torque stays flat
    instead of humping and the clutch heats less; in a downshift it is asked for
    `engine_assist` of the inertia torque on top of its own (rev matching, less torque hole).
    The designed time is stretched where the inertia torque the car would feel would change
    faster than the jerk target (a skip shift, a high engine speed)."""

    name = "inertia_phase"
    BLEND_S = 0.1  # s: a turned shift's clutches come from where they were to the phase's commands

    def enter(self, tcu, t: float, m) -> None:
        cal, shift = tcu.cal, tcu.shift_calibration
        self.start = t
        self.gap = m.engine_speed - self._target(tcu, m)
        self.carrier = tcu.on_coming if tcu.inertia_last else tcu.off_going
        # sign of the carrier's slip while it acts: positive if the engine turns faster than its shaft
        engine_rises = not tcu.shift.upshift
        self.sign = -1.0 if engine_rises == (self.carrier == tcu.on_coming) else 1.0
        limit = cal.clutch.max_capacity
        self.pid = PID(shift.speed_pid["kp"], shift.speed_pid["ki"], shift.speed_pid["kd"], tcu.step, -limit, limit,
                       derivative_filter_s=shift.speed_pid["derivative_filter_s"])
        self.engine_torque = m.engine_torque_demand  # what the pedal asks of the engine (the ECU reports it)
        # a shift turned round (a change of mind, a turn to the other power type) hands its clutches
        # over as they are: each comes from what it held to what the phase asks over BLEND_S, not
        # in a step
        self.entry = {s: tcu.capacity[s] for s in ("odd", "even")} if tcu.shift.turned else None
        carrier_gear = tcu.shift.to_gear if self.carrier == tcu.on_coming else tcu.shift.from_gear
        self.duration = inertia_time(cal, tcu.shift.kind, self.gap, carrier_gear, self.engine_torque,
                                     self._target(tcu, m))

    def _target(self, tcu, m) -> float:
        margin = tcu.shift_calibration.speed_margin
        on_speed = tcu.shaft_speed(m, tcu.on_coming)
        return on_speed * (1.0 + margin if not tcu.shift.upshift else 1.0 - margin)

    def update(self, tcu, t: float, m) -> str | None:
        cal, shift = tcu.cal, tcu.shift_calibration
        kind = tcu.shift.kind
        progress = min((t - self.start) / self.duration, 1.0)
        # the on-coming shaft speeds up or slows down with the car: follow it
        shaft_acceleration = tcu.shaft_acceleration(m, tcu.target)
        designed = self._target(tcu, m) + self.gap * (1.0 - half_cosine(progress))
        speed_change = (-self.gap * 0.5 * math.pi / self.duration * math.sin(math.pi * progress)
                        if progress < 1.0 else 0.0)
        inertia_torque = cal.engine_inertia * (shaft_acceleration + speed_change)
        correction = self.pid.update(m.engine_speed - designed)
        # torque the clutches must take off the engine; in a power-on downshift the off-going
        # clutch is fed the torque the phase began with, so that a tip-in during it goes into the
        # engine's speed change (the PID catches it) rather than straight to the wheels
        engine = min(m.engine_torque, max(self.engine_torque, 0.0)) if kind == "power_on_downshift" else m.engine_torque
        demand = engine - inertia_torque + correction
        carrier = min(max(self.sign * demand, 0.0), cal.clutch.max_capacity)
        if tcu.inertia_last and self.sign * tcu.slip(m, self.carrier) < 0.0:
            carrier = tcu.clamp_capacity(m)  # the engine has passed the new speed: close the clutch on it
        residual = demand - self.sign * carrier
        other = tcu.on_coming if self.carrier == tcu.off_going else tcu.off_going
        blend = max(0.0, 1.0 - (t - self.start) / self.BLEND_S) if self.entry is not None else 0.0
        tcu.capacity[self.carrier] = carrier + blend * (self.entry[self.carrier] - carrier) if blend else carrier
        tcu.capacity[other] = blend * self.entry[other] if blend else 0.0
        change_torque = cal.engine_inertia * abs(speed_change)
        if kind == "power_on_upshift" and shift.torque_reduction > 0.0:
            cut = min(shift.torque_reduction * max(self.engine_torque, 0.0), change_torque)
            tcu.torque_max = max(self.engine_torque, 0.0) - cut
        elif kind == "power_off_upshift" and residual > 0.0:  # the drag alone is too slow
            tcu.capacity[tcu.on_coming] = max(tcu.capacity[tcu.on_coming],
                                              (1.0 - blend) * min(residual, cal.clutch.max_capacity))
        elif kind in ("power_on_downshift", "power_off_downshift"):
            # rev matching: the engine gives its share of the inertia torque on top of the pedal's,
            # asked for `engine_assist_lead_s` ahead (the air path lags) so that it has gone by lock-up
            ahead = min((t - self.start + shift.engine_assist_lead_s) / self.duration, 1.0)
            change_ahead = (cal.engine_inertia * 0.5 * math.pi * abs(self.gap) / self.duration
                            * math.sin(math.pi * ahead))
            request = min(max(self.engine_torque, 0.0) + shift.engine_assist * change_ahead,
                          cal.engine_full_load(m.engine_speed))
            tcu.torque_min = request if request > 0.0 else tcu.no_torque_request
        if tcu.inertia_last:
            return DONE if tcu.locked(tcu.slip(m, tcu.on_coming)) else None
        # inertia phase first: it ends once the engine has crossed the on-coming shaft's speed
        slip_on = tcu.slip(m, tcu.on_coming)
        crossed = slip_on >= 0.0 if not tcu.shift.upshift else slip_on <= 0.0
        return NEXT if crossed else None


class Handover:
    """Torque phase after the inertia phase (power-on downshift, power-off upshift): the engine
    has reached the on-coming shaft's speed. The off-going clutch ramps out and the on-coming one
    rises (to just over the engine torque, power on; to its clamp, power off) along half cosines
    over `handover_s` (longer where the change of the wheels' torque would jerk beyond the
    target). In a power-on downshift the engine torque is held to what the two clutches carry,
    less what closes the slip, so the engine settles on the new speed while the wheels' torque
    rises; in a power-off upshift the on-coming clutch takes at once the drag the off-going
    one leaves on the engine, so the engine does not sag below the new speed. Done when both
    ramps are over and the on-coming clutch is locked."""

    name = "handover"

    def enter(self, tcu, t: float, m) -> None:
        cal = tcu.cal
        self.start = t
        self.off_start = tcu.capacity[tcu.off_going]
        self.on_start = tcu.capacity[tcu.on_coming]
        # the off-going clutch slips with the engine above its shaft in a downshift, below in an upshift
        self.off_sign = -1.0 if tcu.shift.upshift else 1.0
        self.power_on = tcu.shift.kind == "power_on_downshift"
        # the wheels' torque passes from what the off-going clutch carries to the engine torque in
        # the new gear: a half cosine whose peak jerk stays below the target. The engine torque is
        # taken where the pedal has it heading (its manifold may still be filling after a tip-in),
        # and the on-coming clutch never rises faster than that half cosine's steepest slope
        heading = max(abs(m.engine_torque_demand), tcu.schedule.asked_torque(m, tcu.last_throttle))
        self.duration = handover_time(cal, tcu.shift.kind, self.off_start * abs(cal.overall_ratio(tcu.shift.from_gear)),
                                      heading * abs(cal.overall_ratio(tcu.shift.to_gear)))
        if self.power_on:
            budget = cal.schedule.kickdown_max_s - (t - tcu.shift.start_s)
            quickest = max(self.duration / HANDOVER_JERK_HEADROOM, cal.shifts[tcu.shift.kind].handover_s)
            self.duration = min(self.duration, max(budget, quickest))
        self.on_rate = max(0.5 * math.pi * max(HANDOVER_MARGIN * heading - self.on_start, 0.0) / self.duration,
                           tcu.smooth_rate(tcu.shift.to_gear))
        self.on_last = self.on_start

    def update(self, tcu, t: float, m) -> str | None:
        cal = tcu.cal
        x = min((t - self.start) / self.duration, 1.0)
        smooth = half_cosine(x)
        off = self.off_start * (1.0 - smooth)
        # power on, the on-coming clutch rises to a little over the engine torque (the wheels' torque
        # follows it, so its ramp is the shift's jerk); the clamp comes after lock-up, in drive.
        # Lifted off in the handover (the engine at the new speed already), it closes on the engine
        # as in a power-off one, no faster than its slope
        lifted = self.power_on and m.engine_torque_demand < cal.power_on_torque
        target = HANDOVER_MARGIN * abs(m.engine_torque_demand) if self.power_on and not lifted \
            else tcu.clamp_capacity(m)
        on = self.on_start + (max(target, self.on_start) - self.on_start) * smooth
        if self.power_on:
            on = min(on, self.on_last + self.on_rate * tcu.step)
            self.on_last = on
        tcu.torque_min = tcu.no_torque_request
        if self.power_on and not lifted and x < 1.0:
            # the engine gives what the clutches pass on, plus what keeps it turning with the car,
            # less what closes the slip left on the on-coming clutch within SLIP_CLOSING_S
            shaft_acceleration = tcu.shaft_acceleration(m, tcu.target)
            closing = cal.engine_inertia * max(tcu.slip(m, tcu.on_coming), 0.0) / SLIP_CLOSING_S
            tcu.torque_max = on + off + cal.engine_inertia * max(shaft_acceleration, 0.0) - closing
        else:
            on = max(on, abs(m.engine_torque - self.off_sign * off))
        tcu.capacity[tcu.off_going] = off
        tcu.capacity[tcu.on_coming] = min(on, cal.clutch.max_capacity)
        locked = tcu.locked(tcu.slip(m, tcu.on_coming))
        risen = not self.power_on or lifted or on >= min(target, cal.clutch.max_capacity) - 1e-9
        return DONE if x >= 1.0 and locked and risen else None


SHIFT_PHASES = {phase.name: phase for phase in (TorquePhase, InertiaPhase, Handover)}
