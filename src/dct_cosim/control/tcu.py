"""Transmission control unit: launch, creep, gear preselection, shift schedule, upshift and downshift.

The phases of the TCU form one explicit state machine; every transition is in `update`.
The TCU sees only what a real one sees: speeds, clutch slip, the engine torque the engine
controller reports, the vehicle speed, the synchronizer slip, the throttle and the clock.

Sign conventions: clutch commands are torque capacities (N.m, >= 0); gear 0 is neutral,
-1 reverse; odd gears (1, 3, 5, R) sit on the solid shaft behind CL1, even gears on the
hollow shaft behind CL2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dct_cosim.control.pid import PID
from dct_cosim.control.tables import Table1D

KMH = 1 / 3.6
RAD_S_TO_RPM = 30 / math.pi


NO_TORQUE_LIMIT = 1000.0  # N.m: an engine torque limit that never acts (the FMU input range)


@dataclass
class Commands:
    """What the TCU sends to the plant each step."""

    clutch1: float = 0.0
    clutch2: float = 0.0
    gear_odd: float = 1.0
    gear_even: float = 0.0
    engine_torque_max: float = NO_TORQUE_LIMIT   # torque intervention (spark retard): deliver at most this
    engine_torque_min: float = -NO_TORQUE_LIMIT  # torque request (throttle blip): deliver at least this


@dataclass
class ShiftRecord:
    """Timing and quality of one shift, filled in as it happens."""

    from_gear: int
    to_gear: int
    start_s: float
    kind: str
    inertia_start_s: float | None = None
    torque_start_s: float | None = None
    end_s: float | None = None
    flare_rad_s: float = 0.0
    flare_ratio: float = 0.0
    output_torque_start: float = 0.0
    torque_phase_min_output_torque: float = math.inf

    def summary(self) -> dict:
        first_phase = self.torque_start_s if self.kind == "upshift" else self.inertia_start_s
        second_phase = self.inertia_start_s if self.kind == "upshift" else self.torque_start_s
        end = self.end_s
        torque_phase = inertia_phase = None
        if self.kind == "upshift":
            if second_phase is not None:
                torque_phase = second_phase - first_phase
                inertia_phase = (end - second_phase) if end is not None else None
        else:
            if second_phase is not None:
                inertia_phase = second_phase - first_phase
                torque_phase = (end - second_phase) if end is not None else None
        result = {
            "from_gear": self.from_gear,
            "to_gear": self.to_gear,
            "kind": self.kind,
            "start_s": self.start_s,
            "torque_phase_s": torque_phase,
            "inertia_phase_s": inertia_phase,
            "duration_s": (end - self.start_s) if end is not None else None,
            "completed": end is not None,
            "engine_flare_rpm": self.flare_rad_s * RAD_S_TO_RPM,
            "engine_flare_ratio": self.flare_ratio,
        }
        if self.kind == "upshift" and self.output_torque_start > 0:
            result["torque_phase_min_output_torque_ratio"] = (
                self.torque_phase_min_output_torque / self.output_torque_start
                if math.isfinite(self.torque_phase_min_output_torque) else None)
        return result


@dataclass
class Calibration:
    """All TCU calibration data (from the calibration file)."""

    # plant data the TCU knows (gear ratios and final drives)
    gear_ratios: dict[int, float]
    final_drive: dict[int, float]
    tire_radius: float
    # clutch limits
    clutch_max: float
    clamp_margin: float
    clamp_offset: float
    clamp_rate: float
    lock_slip: float
    lock_hold_s: float
    slip_detect: float
    # launch and creep
    launch_pid: dict
    launch_max: float
    creep_pid: dict
    creep_max: float
    creep_speed_kmh: float
    creep_ramp_s: float
    # synchronizers
    sync_settle_s: float
    sync_slip: float
    # upshift
    up_off_torque: Table1D
    up_on_torque: Table1D
    up_torque_timeout_s: float
    up_off_release_s: float
    up_inertia_time_s: float
    up_on_feed_forward: float
    up_inertia_feed_forward: float
    up_pull_through: float
    up_pid: dict
    # downshift
    down_off_torque: Table1D
    down_on_torque: Table1D
    down_trigger_ratio: float
    down_inertia_timeout_s: float
    down_off_release_s: float
    # schedule
    schedule_throttle: list[float]
    upshift_kmh: dict[int, Table1D]
    downshift_kmh: dict[int, Table1D]
    min_gear_time_s: float
    top_gear: int = 6

    def overall_ratio(self, gear: int) -> float:
        """Engine-side speed over output-shaft speed in `gear`."""
        return self.gear_ratios[gear] * self.final_drive[gear]


def shaft_of(gear: int) -> str:
    return "even" if gear in (2, 4, 6) else "odd"


class TransmissionController:
    """The TCU state machine."""

    def __init__(self, calibration: Calibration, step: float, mode: str = "drive",
                 forced_shifts: list[tuple[float, int]] | None = None, schedule: bool = True,
                 start_gear: int = 1, start_phase: str | None = None) -> None:
        self.cal = calibration
        self.step = step
        self.forced_shifts = sorted(forced_shifts or [])
        self.use_schedule = schedule
        self.gear = start_gear
        self.phase = start_phase or ("creep" if mode == "creep" else "launch")
        self.commands = Commands(gear_odd=start_gear if shaft_of(start_gear) == "odd" else 0,
                                 gear_even=start_gear if shaft_of(start_gear) == "even" else 0)
        self.capacity = {"odd": 0.0, "even": 0.0}
        if self.phase == "drive":
            self.capacity[shaft_of(start_gear)] = calibration.clutch_max
        self.preselected = {"odd": self.commands.gear_odd, "even": self.commands.gear_even}
        self.preselect_time = {"odd": -math.inf, "even": -math.inf}
        self.launch_pid = self._pid(calibration.launch_pid, calibration.launch_max)
        self.creep_pid = self._pid(calibration.creep_pid, calibration.creep_max)
        self.shift_pid = self._pid(calibration.up_pid, calibration.clutch_max)
        self.lock_timer = 0.0
        self.lock_time_s: float | None = None
        self.shifts: list[ShiftRecord] = []
        self.shift: ShiftRecord | None = None
        self.target: int | None = None
        self.phase_start = 0.0
        self.off_capacity_at_phase = 0.0
        self.gear_since = 0.0
        self.target_ratio_from = 0.0

    def _pid(self, gains: dict, limit: float) -> PID:
        return PID(gains["kp"], gains["ki"], gains["kd"], self.step, 0.0, limit,
                   derivative_filter_s=gains.get("derivative_filter_s", 0.01))

    # -- helpers -----------------------------------------------------------------------
    def _shaft_speed(self, m, shaft: str) -> float:
        return m.solid_shaft_speed if shaft == "odd" else m.hollow_shaft_speed

    def _slip(self, m, shaft: str) -> float:
        return m.clutch1_slip_speed if shaft == "odd" else m.clutch2_slip_speed

    def _speed_ratio(self, m) -> float:
        """Actual overall ratio, clutch input side over output shaft (i_actual of Eq. 36)."""
        return m.clutch_input_speed / max(m.output_shaft_speed, 1e-3)

    def _sync_slip(self, m, shaft: str) -> float:
        return m.sync_odd_slip_speed if shaft == "odd" else m.sync_even_slip_speed

    def _clamp_capacity(self, engine_torque: float) -> float:
        cal = self.cal
        return min(cal.clutch_max, cal.clamp_margin * max(engine_torque, 0.0) + cal.clamp_offset)

    def _ramp(self, shaft: str, target: float) -> float:
        step = self.cal.clamp_rate * self.step
        current = self.capacity[shaft]
        self.capacity[shaft] = min(target, current + step) if target > current else max(target, current - step)
        return self.capacity[shaft]

    def _preselect(self, shaft: str, gear: int, t: float) -> None:
        if self.preselected[shaft] != gear:
            self.preselected[shaft] = gear
            self.preselect_time[shaft] = t

    def _synchronized(self, m, shaft: str, t: float) -> bool:
        return (t - self.preselect_time[shaft] >= self.cal.sync_settle_s
                and abs(self._sync_slip(m, shaft)) < self.cal.sync_slip)

    def _locked(self, slip: float) -> bool:
        if abs(slip) < self.cal.lock_slip:
            self.lock_timer += self.step
        else:
            self.lock_timer = 0.0
        return self.lock_timer >= self.cal.lock_hold_s

    def _scheduled_gear(self, m, throttle: float) -> int:
        cal = self.cal
        speed_kmh = m.vehicle_speed / KMH
        gear = self.gear
        if gear < cal.top_gear and gear in cal.upshift_kmh and speed_kmh > cal.upshift_kmh[gear](throttle):
            return gear + 1
        if gear > 1 and gear in cal.downshift_kmh and speed_kmh < cal.downshift_kmh[gear](throttle):
            return gear - 1
        return gear

    def _next_gear_to_preselect(self, m, throttle: float) -> int:
        """On the idle shaft, the neighbour gear the car is heading for."""
        cal = self.cal
        gear = self.gear
        if gear <= 1:
            return 2
        if gear >= cal.top_gear:
            return gear - 1
        speed_kmh = m.vehicle_speed / KMH
        up = cal.upshift_kmh[gear](throttle)
        down = cal.downshift_kmh[gear](throttle)
        return gear + 1 if speed_kmh > 0.5 * (up + down) else gear - 1

    # -- the state machine ---------------------------------------------------------------
    def update(self, t: float, m, throttle: float) -> Commands:
        """One TCU sample: measurements `m` (plant outputs by name) -> commands."""
        cal = self.cal
        phase = self.phase
        on_shaft = shaft_of(self.gear)
        other = "even" if on_shaft == "odd" else "odd"
        engine_torque = m.engine_torque
        reference = max(engine_torque, 1.0)  # the torque the shift tables are ratios of
        tau = t - self.phase_start

        if phase == "creep":
            # the target speed ramps up from rest, so the car approaches it from below
            target = cal.creep_speed_kmh * KMH * min(1.0, t / cal.creep_ramp_s)
            error = target - m.vehicle_speed
            self.capacity[on_shaft] = self.creep_pid.update(error)
            self.capacity[other] = 0.0

        elif phase == "launch":
            # Eq. (35): TCL1 = PID(we - w3), 0 <= TCL1 <= TCL1max, until CL1 locks
            self.capacity[on_shaft] = self.launch_pid.update(m.engine_speed - self._shaft_speed(m, on_shaft))
            self.capacity[other] = 0.0
            self._preselect(other, 2, t)
            if self._locked(self._slip(m, on_shaft)):
                self.lock_time_s = t
                self.phase = "drive"
                self.gear_since = t

        elif phase == "drive":
            self._ramp(on_shaft, self._clamp_capacity(engine_torque))
            self.capacity[other] = 0.0
            target = self._desired_gear(t, m, throttle)
            if target == self.gear:
                self._preselect(other, self._next_gear_to_preselect(m, throttle), t)
            elif shaft_of(target) == other:
                if self.preselected[other] != target:
                    self._preselect(other, target, t)
                elif self._synchronized(m, other, t):
                    self._start_shift(t, m, target)

        elif phase == "upshift_torque":
            off, on = self._clutches()
            self.capacity[off] = reference * cal.up_off_torque(tau)
            self.capacity[on] = reference * cal.up_on_torque(tau)
            self.shift.torque_phase_min_output_torque = min(self.shift.torque_phase_min_output_torque,
                                                            m.output_shaft_torque)
            # the torque phase ends when the off-going clutch slips or, unloaded, has been released
            slipping = abs(self._slip(m, off)) > cal.slip_detect
            released = tau >= cal.up_off_torque.end and self.capacity[off] <= 0.0
            if slipping or released or tau > cal.up_torque_timeout_s:
                self._enter("upshift_inertia", t)
                self.shift.inertia_start_s = t
                self.off_capacity_at_phase = self.capacity[off]
                self.target_ratio_from = self._speed_ratio(m)
                self.shift_pid.reset(integral=0.0)

        elif phase == "upshift_inertia":
            off, on = self._clutches()
            self.capacity[off] = self.off_capacity_at_phase * max(0.0, 1.0 - tau / cal.up_off_release_s)
            # Eq. (36): on-coming by PID on the speed ratio against a designed ratio change
            # aim a little past the new ratio so that the slip closes instead of creeping in
            ratio_to = cal.overall_ratio(self.target) * (1.0 - cal.up_pull_through)
            span = ratio_to - self.target_ratio_from
            progress = min(tau / cal.up_inertia_time_s, 1.0)
            designed = self.target_ratio_from + span * 0.5 * (1 - math.cos(math.pi * progress))
            designed_rate = (span * 0.5 * math.pi / cal.up_inertia_time_s * math.sin(math.pi * progress)
                             if progress < 1.0 else 0.0)
            actual = self._speed_ratio(m)
            # feed-forward: engine torque plus the torque that decelerates the engine-side inertia
            # along the designed ratio; the PID corrects what the model misses.
            inertia_torque = -cal.up_inertia_feed_forward * designed_rate * m.output_shaft_speed
            feed_forward = cal.up_on_feed_forward * reference + inertia_torque
            # actual above designed: the engine is too fast, more on-coming torque is needed
            self.capacity[on] = self.shift_pid.update(actual - designed, feed_forward=feed_forward)
            self._track_flare(m, off)
            if self._locked(self._slip(m, on)):
                self._finish_shift(t)

        elif phase == "downshift_inertia":
            off, on = self._clutches()
            self.capacity[off] = reference * cal.down_off_torque(tau)
            self.capacity[on] = 0.0
            self._track_flare(m, on)
            on_side = self._shaft_speed(m, on)
            if m.clutch_input_speed >= cal.down_trigger_ratio * on_side or tau > cal.down_inertia_timeout_s:
                self._enter("downshift_torque", t)
                self.shift.torque_start_s = t
                self.off_capacity_at_phase = self.capacity[off]

        elif phase == "downshift_torque":
            off, on = self._clutches()
            self.capacity[off] = self.off_capacity_at_phase * max(0.0, 1.0 - tau / cal.down_off_release_s)
            self.capacity[on] = reference * cal.down_on_torque(tau)
            self._track_flare(m, on)
            if self._locked(self._slip(m, on)):
                self._finish_shift(t)

        commands = self.commands
        commands.clutch1 = self.capacity["odd"]
        commands.clutch2 = self.capacity["even"]
        commands.gear_odd = self.preselected["odd"]
        commands.gear_even = self.preselected["even"]
        return commands

    def _desired_gear(self, t: float, m, throttle: float) -> int:
        if self.forced_shifts and t >= self.forced_shifts[0][0]:
            return self.forced_shifts[0][1]
        if self.use_schedule and t - self.gear_since >= self.cal.min_gear_time_s:
            return self._scheduled_gear(m, throttle)
        return self.gear

    def _clutches(self) -> tuple[str, str]:
        return shaft_of(self.gear), shaft_of(self.target)

    def _enter(self, phase: str, t: float) -> None:
        self.phase = phase
        self.phase_start = t
        self.lock_timer = 0.0

    def _start_shift(self, t: float, m, target: int) -> None:
        kind = "upshift" if target > self.gear else "downshift"
        self.target = target
        self.shift = ShiftRecord(self.gear, target, t, kind, output_torque_start=m.output_shaft_torque)
        if self.forced_shifts and t >= self.forced_shifts[0][0]:
            self.forced_shifts.pop(0)
        if kind == "upshift":
            self._enter("upshift_torque", t)
            self.shift.torque_start_s = t
        else:
            self._enter("downshift_inertia", t)
            self.shift.inertia_start_s = t

    def _track_flare(self, m, shaft: str) -> None:
        """Engine speed above the reference shaft (off-going in upshifts, on-coming in downshifts)."""
        reference = self._shaft_speed(m, shaft)
        flare = m.engine_speed - reference
        if flare > self.shift.flare_rad_s:
            self.shift.flare_rad_s = flare
            self.shift.flare_ratio = flare / max(reference, 1e-6)

    def _finish_shift(self, t: float) -> None:
        off, on = self._clutches()
        self.capacity[off] = 0.0
        self.shift.end_s = t
        self.shifts.append(self.shift)
        self.shift = None
        self.gear = self.target
        self.target = None
        self.gear_since = t
        self.phase = "drive"
        self.lock_timer = 0.0

    def records(self) -> list[dict]:
        """Every shift so far, the one under way included."""
        done = [record.summary() for record in self.shifts]
        if self.shift is not None:
            done.append(self.shift.summary())
        return done
