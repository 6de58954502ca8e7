"""The phases in which one clutch works alone: standstill, creep, launch and drive (locked in
gear), and the hill hold that keeps the brake on while the clutch takes up the load.

Each phase is a small class: `enter` remembers what the phase starts from, `update` is a
function of that state, the controller's read-only view, the measurements and the driver's
inputs, and returns `DriveOffCommands`: the clutches of the gear in use and of the idle shaft,
the gear selections and requests it makes, and the phase to go to (drive asks for "shift" when
a shift is to begin). The controller (tcu.py) applies them and holds the table of transitions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration
from dct_cosim.control.phase import ControllerView, DriverInputs, LockTimer
from dct_cosim.control.pid import PID
from dct_cosim.control.tables import half_cosine

KMH = 1 / 3.6
GRAVITY = 9.80665


@dataclass(init=False, slots=True)
class DriveOffCommands:
    """What a drive-off phase commands for the next step (None: as it is)."""

    on_clutch: float | None = None     # N.m, the clutch of the gear the car is in
    idle_clutch: float | None = None   # N.m, the idle shaft's clutch
    torque_min: float | None = None    # N.m, an engine torque request
    select: int | None = None          # the selection on the shaft of the car's gear (0: neutral)
    preselect: int | None = None       # the idle shaft's new preselection
    declutched: bool = False           # both clutches open: 1st becomes the car's gear (a coast ends in it)
    protection_hold: bool = False      # a hot clutch lets go: the brakes hold the car
    follow_brake: float | None = None  # the hill hold watches the driver's brake at standstill
    hold: bool = False                 # the hill hold takes over the brake now
    shift: tuple[int, str] | None = None  # the gear to shift to and why (with next = "shift")
    next: str | None = None            # the phase to go to

    def __init__(self, on_clutch: float | None = None, idle_clutch: float | None = None,
                 torque_min: float | None = None, select: int | None = None, preselect: int | None = None,
                 declutched: bool = False, protection_hold: bool = False, follow_brake: float | None = None,
                 hold: bool = False, shift: tuple[int, str] | None = None, next: str | None = None) -> None:
        # written out, not generated: mypyc compiles it (a dataclass's own __init__ runs interpreted)
        self.on_clutch = on_clutch
        self.idle_clutch = idle_clutch
        self.torque_min = torque_min
        self.select = select
        self.preselect = preselect
        self.declutched = declutched
        self.protection_hold = protection_hold
        self.follow_brake = follow_brake
        self.hold = hold
        self.shift = shift
        self.next = next


LAUNCH_GEARS = (1, 2, -1)  # the gears a car drives off in: a clutch may slip to launch in these
RELEASE_MARGIN = 1.1  # a clutch letting go in drive comes at once to this much over what it carries


class DriveOffPhase:
    """What every drive-off phase has: a name, an entry, and a gear it may choose before its update."""

    name: ClassVar[str] = ""

    def enter(self, view: ControllerView, t: float, m: Measurements) -> None:
        pass

    def gear_change(self, view: ControllerView, m: Measurements, inputs: DriverInputs) -> int | None:
        """A new gear for the car to be in before this step's update (both clutches open, it is
        selected at once), or None."""
        return None

    def update(self, view: ControllerView, t: float, m: Measurements, inputs: DriverInputs) -> DriveOffCommands:
        raise NotImplementedError


class Standstill(DriveOffPhase):
    """Stopped with the brake pressed: the clutch open (no creep against the brake, no heat)."""

    name: ClassVar[str] = "standstill"

    def update(self, view: ControllerView, t: float, m: Measurements, inputs: DriverInputs) -> DriveOffCommands:
        drive_off = view.cal.drive_off
        commands = DriveOffCommands(on_clutch=0.0, select=view.drive_off_selection(m, view.gear, needed=True),
                                    follow_brake=inputs.brake)
        if inputs.throttle > drive_off.launch_throttle and view.mode != "creep":
            commands.hold, commands.next = True, "launch"
        elif inputs.brake < drive_off.brake_hold:
            commands.hold, commands.next = True, "creep"
        return commands


class Creep(DriveOffPhase):
    """Off the pedal: the clutch slips to hold the creep speed (PID on the speed error); the
    brake takes the creep torque away, and stopped with the brake on the clutch opens."""

    name: ClassVar[str] = "creep"

    def enter(self, view: ControllerView, t: float, m: Measurements) -> None:
        drive_off = view.cal.drive_off
        self.start = t
        self.start_speed = max(_direction(view) * m.vehicle_speed, 0.0)
        self.pid = PID.from_gains(drive_off.creep_pid, view.step, 0.0, drive_off.creep_max)

    def _launching(self, view: ControllerView, inputs: DriverInputs) -> bool:
        return inputs.throttle > view.cal.drive_off.launch_throttle and view.mode != "creep"

    def gear_change(self, view: ControllerView, m: Measurements, inputs: DriverInputs) -> int | None:
        """Rolling, the car drives off in the gear for its speed."""
        if not self._launching(view, inputs):
            return None
        gear = view.drive_off_gear(m, inputs.throttle)
        return gear if gear != view.gear else None

    def update(self, view: ControllerView, t: float, m: Measurements, inputs: DriverInputs) -> DriveOffCommands:
        drive_off = view.cal.drive_off
        # the target speed ramps up from where the car is, so the car approaches it from below
        target_speed = drive_off.creep_speed_kmh * KMH
        progress = min((t - self.start) / drive_off.creep_ramp_s, 1.0)
        target = self.start_speed + (target_speed - self.start_speed) * progress if self.start_speed < target_speed \
            else target_speed
        error = target - _direction(view) * m.vehicle_speed
        launching = self._launching(view, inputs)
        select = view.drive_off_selection(m, view.gear, needed=launching or error > 0.0)
        capacity = self.pid.update(error) * max(0.0, 1.0 - inputs.brake / drive_off.brake_hold)
        # the creep torque comes at the smooth rate (the brake let go, the car picks up without a jolt)
        rising = view.capacity[view.on_shaft] + view.smooth_rate(view.gear) * view.step
        commands = DriveOffCommands(select=select, on_clutch=0.0)
        if select is None:  # (a gear selected or deselected now is not in: the clutch stays open)
            commands.on_clutch, commands.protection_hold = view.engage(min(capacity, rising), m, t)
        if launching:
            commands.next = "launch"
        elif inputs.brake >= drive_off.brake_hold and view.stopped(m):
            commands.next = "standstill"
        return commands


class Launch(DriveOffPhase):
    """Launch control: the clutch takes up the engine torque as the engine speeds up from where
    it was to the launch speed of the pedal (the feed-forward grows with the square of the way
    there, so the engine settles at the launch speed without a jolt) and then holds it there
    while the car picks up. Once the shaft has come close, the
    lock-up: the engine's designed acceleration rises smoothly from zero to the shaft's over
    `lockup_s`, which closes the slip just as the two accelerations meet, so the clutch torque
    passes from Te to Te - Je*a without a step (no lock-up shock). The clutch capacity is a
    feed-forward share of the engine torque minus the designed inertia torque plus a PID on the
    engine speed error (Eq. (35) of the paper is the case of a launch speed equal to the
    shaft's); it never drops below what the clutch held when the launch began (the car does not
    roll back as the pedal goes down), and the anti-stall opens the clutch as the engine nears
    stall."""

    name: ClassVar[str] = "launch"
    ACCELERATION_FILTER_S: ClassVar[float] = 0.05  # the shaft's acceleration, low-passed against driveline shuffle
    REV_MATCH_S: ClassVar[float] = 0.3       # s: a rolling re-engagement brings the engine up to its shaft this fast

    def enter(self, view: ControllerView, t: float, m: Measurements) -> None:
        drive_off = view.cal.drive_off
        self.start = t
        self.engine_start = m.engine_speed
        self.floor = view.capacity[view.on_shaft]
        self.lockup_start: float | None = None
        self.designed_slip = 0.0
        self.shaft_acceleration = 0.0
        self.holding = False
        self.pid = PID.from_gains(drive_off.launch_pid, view.step, 0.0, drive_off.launch_max)
        self.lock = LockTimer()
        # entered with the clutch locked (the engine lugged in gear, see Drive): it slips from the
        # engine's torque on, and locks up again only once the engine is back at the launch speed
        self.relaunch = abs(view.slip(m, view.on_shaft)) < view.cal.clutch.lock_slip and self.floor > 0.0
        if self.relaunch:
            self.floor = min(self.floor, max(m.engine_torque, 0.0))

    def update(self, view: ControllerView, t: float, m: Measurements, inputs: DriverInputs) -> DriveOffCommands:
        cal, drive_off = view.cal, view.cal.drive_off
        dt = view.step
        on = view.on_shaft
        shaft = view.shaft_speed(m, on)
        slip = m.engine_speed - shaft
        raw = view.shaft_acceleration(m, view.gear)
        self.shaft_acceleration += dt / (self.ACCELERATION_FILTER_S + dt) * (raw - self.shaft_acceleration)
        rising = max(self.shaft_acceleration, 0.0)
        if self.lockup_start is None and shaft > 0.0 and (self.holding or not self.relaunch) and (
                slip < drive_off.lockup_slip or slip < 0.5 * rising * drive_off.lockup_s):
            self.lockup_start, self.designed_slip = t, max(slip, 0.0)
        commands = DriveOffCommands()
        if slip < -drive_off.lockup_slip:
            # rolling faster than the engine turns (a re-engagement): the engine is asked up to the
            # shaft's speed within REV_MATCH_S (rev matching), then the clutch closes on it
            commands.torque_min = min(cal.engine_full_load(m.engine_speed),
                                      m.engine_torque_demand + cal.engine_inertia * -slip / self.REV_MATCH_S)
        take_up = 1.0
        if self.lockup_start is None:
            designed = max(view.launch_speed(inputs.throttle, m), self.engine_start + 1.0)
            designed_rate = 0.0
            take_up = min(max((m.engine_speed - self.engine_start) / (designed - self.engine_start), 0.0), 1.0) ** 2
        else:
            x = (t - self.lockup_start) / drive_off.lockup_s
            engine_rate = rising * half_cosine(x)
            closing = (rising - engine_rate) if x < 1.0 else self.designed_slip / 0.05
            self.designed_slip = max(self.designed_slip - closing * dt, 0.0)
            designed = shaft + self.designed_slip
            designed_rate = engine_rate if x < 1.0 else rising
        feed_forward = (drive_off.launch_feed_forward * take_up * max(m.engine_torque, 0.0)
                        - cal.engine_inertia * designed_rate)
        error = m.engine_speed - designed
        self.holding = self.holding or error >= 0.0 or self.lockup_start is not None
        # the PID holds the engine once it has reached the launch speed; before, the take-up alone
        capacity = self.pid.update(error, feed_forward=feed_forward) if self.holding else feed_forward
        # the clutch torque rises no faster than the take-up rate (the launch's jerk)
        capacity = min(max(capacity, self.floor), view.capacity[on] + drive_off.launch_rate * dt)
        if slip < -drive_off.lockup_slip:
            capacity = 0.0  # rev matching: the clutch waits for the engine (it would brake the car)
        commands.on_clutch, commands.protection_hold = view.engage(capacity, m, t)
        if self.lock.locked(view, slip):
            commands.next = "drive"
        elif inputs.throttle < 0.5 * drive_off.launch_throttle:
            commands.next = "creep"
        return commands


class Drive(DriveOffPhase):
    """In gear, clutch locked at its clamp; the schedule picks the gear, the idle shaft gets the
    gear the car is heading for; at low engine speed off the pedal the clutch slips again (creep,
    in 1st)."""

    name: ClassVar[str] = "drive"

    def __init__(self, declutching: bool = False) -> None:
        self.declutching = declutching  # the clutches are letting go (a coast or a braked stop), see update

    def update(self, view: ControllerView, t: float, m: Measurements, inputs: DriverInputs) -> DriveOffCommands:
        cal, drive_off = view.cal, view.cal.drive_off
        on, idle = view.on_shaft, view.idle_shaft
        idle_clutch = view.released(idle)  # (open after a shift; after one aborted it lets go smoothly)
        commands = DriveOffCommands(idle_clutch=idle_clutch)
        off_pedal = inputs.throttle <= drive_off.launch_throttle
        braking = inputs.brake > 0.0
        request = view.schedule.desired(t, m, inputs.throttle, view.gear, view.gear_since, braking=braking)
        # slowing down off the pedal the clutch lets go and the engine idles: in 1st and 2nd at the
        # declutch speed; braking, in every gear (downshifts one after the other would come too
        # late for a braked stop) and instead of a 2-1, which would be declutched moments later.
        # The car rolls on in neutral with 1st as its gear; a pedal re-engages it (creep, launch).
        # and the wheels driving the engine past its over-speed in a gear with none above (reverse,
        # the top gear) open the clutch too, the pedal released or the rev limiter already cutting
        # the fuel: the engine idles, the car rolls on
        over_speed = (view.gear < 1 or view.gear == cal.top_gear) and m.engine_speed > cal.schedule.over_speed \
            and (m.engine_torque_demand <= cal.power_on_torque or m.engine_fuel_cut > 0.5)
        if over_speed or off_pedal and (view.gear <= 2 or braking) and (
                m.engine_speed < view.declutch_point(m) or (braking and view.gear == 2 and request.gear == 1)):
            self.declutching = True
        elif not off_pedal and not over_speed:
            self.declutching = False  # back on the pedal: the clutch closes again
        if self.declutching:
            # at the smooth rate, but from what the clutch carries: between its clamp and that there
            # is no torque to hand over, and a braked stop would pull the engine down with the car
            # while the clutch came down through it
            carried = abs(view.clutch_torque(m, on))
            commands.on_clutch = on_clutch = min(view.released(on), RELEASE_MARGIN * carried)
            if on_clutch <= 0.0 and idle_clutch <= 0.0:
                commands.declutched, commands.next = True, "creep"
            return commands
        if not off_pedal and view.gear in LAUNCH_GEARS and m.engine_speed < drive_off.anti_stall_speed:
            # the car too slow for its gear with the pedal down (a steep hill, a heavy load): the
            # clutch slips again and the engine comes back to its launch speed, rather than lug
            commands.next = "launch"
            return commands
        commands.on_clutch = view.ramped(on, view.clamp_capacity(m))
        step = view.next_gear_towards(request.gear)
        if step == view.gear:
            # the gear a preselection holds may not spin the idle shaft past its limit (the gear just
            # left, a full-pedal upshift later): the next one is selected at once
            over_spun = view.preselected[idle] != 0 \
                and view.schedule.engine_speed_in(m, view.preselected[idle]) > cal.schedule.preselect_max_speed
            commands.preselect = view.preselection(
                idle, view.schedule.preselect(m, inputs.brake, view.gear, view.preselected[idle]), t,
                for_shift=over_spun)
            return commands
        if view.preselected[idle] != step:
            commands.preselect = view.preselection(idle, step, t, for_shift=True)
            return commands
        # no shift begins while the pedal moves fast the way that may still ask for a lower gear (a
        # downshift, or an upshift during a tip-in); off the pedal, a shift waits for the engine
        # controller's tip-out (begun while the engine still drives, it would take the power-on
        # sequence the driver no longer asks for)
        fast = abs(inputs.pedal_rate) > cal.schedule.pedal_settle_rate
        settling = fast and (step < view.gear or inputs.pedal_rate > 0.0)
        tipping_out = off_pedal and view.demand_falling and m.engine_torque_demand > cal.power_on_torque
        if view.synchronized(m, idle, t) and not settling and not tipping_out:
            commands.shift, commands.next = (step, request.reason), "shift"
        return commands


def _direction(view: ControllerView) -> float:
    """+1 in a forward gear, -1 in reverse: the sign of the car's speed when driven."""
    return -1.0 if view.gear < 0 else 1.0


class HillHold:
    """Keeps the driver's brake on after it is released on a grade until the clutch can hold the
    car (its capacity at the wheels covers the grade load with a margin for an unknown load), or,
    once the driver presses the pedal, for at most `hill_hold_s`; then lets it off over
    `hill_hold_release_s`. Off the pedal and with a clutch that cannot hold (creep on a steep
    hill) the brake stays on: the car does not roll back."""

    def __init__(self, calibration: Calibration) -> None:
        self.cal = calibration
        self.held = 0.0
        self.since: float | None = None
        self.release_start: float | None = None
        self.pedal_since: float | None = None
        self.grade = 0.0

    def arm(self, brake: float) -> None:
        """At standstill: remember the brake the driver holds the car with."""
        self.held = max(self.held, brake) if brake > 0.0 else self.held

    def follow(self, t: float, brake: float, grade_uphill: float) -> None:
        """At standstill, the driver's brake: remembered, and a hold once the driver lets it go."""
        self.arm(brake)
        if brake < self.held:
            self.engage(t, grade_uphill)

    def engage(self, t: float, grade_uphill: float) -> None:
        """The driver lets go of the brake (or presses the pedal): hold if the car faces uphill."""
        if self.since is not None:
            return
        if grade_uphill > self.cal.drive_off.hill_hold_grade and self.held > 0.0:
            self.since, self.release_start, self.grade, self.pedal_since = t, None, grade_uphill, None
        else:
            self.held = 0.0

    LOAD_MARGIN: ClassVar[float] = 1.3  # the car may carry more than the TCU assumes

    def holding_torque(self, grade_uphill: float) -> float:
        """Brake torque (N.m at the wheels) that holds the car on the grade, with the load margin
        (at least the brake the TCU takes for a driver's hold at standstill)."""
        cal = self.cal
        sin_a = abs(grade_uphill) / math.sqrt(1.0 + grade_uphill * grade_uphill)
        load = self.LOAD_MARGIN * cal.drive_off.vehicle_mass * GRAVITY * sin_a * cal.tire_radius
        return max(load, cal.drive_off.brake_hold)

    def brake(self, t: float, clutch_capacity: float, gear: int, throttle: float) -> float:
        """Brake torque the hold adds now (N.m at the wheels)."""
        if self.since is None:
            return 0.0
        cal = self.cal
        drive_off = cal.drive_off
        if self.release_start is None:
            if throttle <= drive_off.launch_throttle:
                self.pedal_since = None
            elif self.pedal_since is None:
                self.pedal_since = t
            load = self.holding_torque(self.grade)
            drive = clutch_capacity * abs(cal.overall_ratio(gear))
            if drive >= load or (self.pedal_since is not None and t - self.pedal_since >= drive_off.hill_hold_s):
                self.release_start = t
        if self.release_start is None:
            return self.held
        left = 1.0 - (t - self.release_start) / drive_off.hill_hold_release_s
        if left <= 0.0:
            self.since, self.held = None, 0.0
            return 0.0
        return self.held * left


DRIVE_OFF_PHASES: dict[str, type[DriveOffPhase]] = {phase.name: phase for phase in (Standstill, Creep, Launch, Drive)}
