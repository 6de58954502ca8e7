"""Transmission control unit: the state machine over the drive-off phases (drive_off.py) and the
shift phases (shifts.py). Its state is one record (state.py), written here only; the phases read
it through the controller's view (view.py, with what every phase shares: clutch clamps and
ramps, lock and synchronizer detection, preselection) and return commands that this applies.

    standstill <-> creep <-> launch -> drive -> shift (phases of its type) -> drive
                     ^                   |
                     +--- 1st/R, slow ---+

A request for another gear during a shift (change of mind) aborts the shift if the on-coming
clutch has taken nothing yet, or turns it round (a new shift back to the gear it came from).
A target on the same shaft is reached through the gear between (6-4 as 6-5-4); a target on the
other shaft is shifted to directly (6-3, 5-2, 4-1).

The TCU sees only what a real one sees: speeds, clutch slips, the engine torque the engine
controller reports, the vehicle speed and acceleration, the synchronizer slips, the pedals,
the road inclination (an inclination sensor) and the clock.
"""

from __future__ import annotations

from typing import ClassVar

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration, ShiftKind
from dct_cosim.control.drive_off import DRIVE_OFF_PHASES, Drive, DriveOffCommands
from dct_cosim.control.phase import NO_TORQUE_LIMIT, DriverInputs
from dct_cosim.control.schedule import ShiftSchedule
from dct_cosim.control.shift_design import shift_type
from dct_cosim.control.shift_record import DONE, NEXT, SEQUENCES, Outcome, ShiftRecord, ShiftState, ShiftSummary
from dct_cosim.control.shifts import SHIFT_PHASES
from dct_cosim.control.state import Commands, TcuState
from dct_cosim.control.view import TcuView
from dct_cosim.gearbox import Shaft

# what may follow each phase; a shift's own phases follow the sequence of its type (shift_record.SEQUENCES)
TRANSITIONS = {
    "standstill": {"creep", "launch"},
    "creep": {"standstill", "launch"},
    "launch": {"drive", "creep"},
    "drive": {"creep", "shift", "launch"},
}
AFTER_SHIFT = "drive"  # where a shift ends, completed or aborted (a change of mind begins the reversed shift)

PEDAL_RATE_FILTER_S = 0.02
TIP_OUT_RATE = 20.0  # N.m/s: the driver's torque demand falling faster than this is a tip-out under way
# (and changing faster than this either way, a change of torque the wheels are taking up)


class TransmissionController:
    """The TCU state machine: its calibration, shift schedule, state record, the view the phases
    (and the engine controller and monitor) read it through, and the log of shifts done."""

    def __init__(self, calibration: Calibration, step: float, mode: str = "drive",
                 forced_shifts: list[tuple[float, int]] | None = None, schedule: bool = True,
                 start_gear: int = 1, start_phase: str | None = None, idle_gear: int | None = None) -> None:
        self.cal = calibration
        self.schedule = ShiftSchedule(calibration, schedule, forced_shifts)
        self.state = TcuState(calibration, step, start_gear, start_phase or "creep", idle_gear)
        self.view = TcuView(calibration, step, mode, self.schedule, self.state)
        self.shifts: list[ShiftRecord] = []  # the log: every shift done, completed, turned or aborted

    # -- the state's writers --------------------------------------------------------------
    def declutch_to_first(self, t: float) -> None:
        """Take 1st as the gear the car is in once the clutch of a forward gear above it has let
        go (the car rolls on, the engine idles): what a coast to a stop ends in. 1st is selected
        when it is needed or its synchronizer has little to do (`drive_off_selection`)."""
        state = self.state
        if state.gear > 1:
            state.gear = 1
            state.gear_since = t

    def select_gear(self, t: float, gear: int) -> None:
        """Make `gear` the gear the car is in, its clutch and the one of the gear it leaves open:
        nothing drives through either shaft, so the gear is selected at once, past any hold."""
        state = self.state
        left = state.on_shaft
        state.gear = gear
        state.gear_since = t
        state.capacity[left] = state.capacity[state.on_shaft] = 0.0
        self._select(state.on_shaft, gear, t)

    def _select(self, shaft: Shaft, gear: int, t: float) -> None:
        state = self.state
        if state.preselected[shaft] != gear:
            state.preselected[shaft] = gear
            state.preselect_time[shaft] = t

    def _withdraw_torque_requests(self, m: Measurements) -> None:
        """After a shift the engine torque comes back at the restore rate, not in a step."""
        state = self.state
        rate = self.cal.torque_restore_rate * self.view.step
        if state.torque_max < NO_TORQUE_LIMIT:
            state.torque_max += rate
            if state.torque_max >= m.engine_torque_demand:
                state.torque_max = NO_TORQUE_LIMIT
        if state.torque_min > -NO_TORQUE_LIMIT:
            state.torque_min -= rate
            if state.torque_min <= m.engine_torque_demand:
                state.torque_min = -NO_TORQUE_LIMIT

    # -- the state machine ---------------------------------------------------------------
    def update(self, t: float, m: Measurements, throttle: float, brake: float = 0.0, grade: float = 0.0) -> Commands:
        """One TCU sample: measurements `m` (plant outputs by name) and the pedals -> commands."""
        view = self.view
        state = self.state
        step = view.step
        pedal_alpha = step / (PEDAL_RATE_FILTER_S + step)  # the pedal rate's low-pass, one sample
        state.pedal_rate += pedal_alpha * ((throttle - state.last_throttle) / step - state.pedal_rate)
        state.last_throttle = throttle
        state.demand_falling = m.engine_torque_demand < state.last_demand - TIP_OUT_RATE * view.step
        state.demand_moving = abs(m.engine_torque_demand - state.last_demand) > TIP_OUT_RATE * view.step
        state.last_demand = m.engine_torque_demand
        inputs = DriverInputs(throttle, brake, grade, state.pedal_rate)
        if not state.entered:
            state.phase.enter(view, t, m)
            state.entered = True
        state.protection.update(t, m, state.capacity)  # the torques asked over the step just made
        limit = self.cal.sync.slip
        if abs(m.sync_odd_slip_speed) >= limit:
            state.unsynchronized_at["odd"] = t
        if abs(m.sync_even_slip_speed) >= limit:
            state.unsynchronized_at["even"] = t
        state.protection_hold = False
        # an intervention no phase asks for any more is withdrawn at the restore rate (a phase that
        # wants one sets it again below)
        self._withdraw_torque_requests(m)
        if state.shift is None:
            gear = state.phase.gear_change(view, m, inputs)
            if gear is not None:
                self.select_gear(t, gear)
            drive_off = state.phase.update(view, t, m, inputs)
            following = self._apply(t, drive_off, grade)
            if following is not None:
                self._leave_drive_off(t, m, following, drive_off.shift)
        else:
            self._shift_sample(t, m, throttle, brake)
        commands = state.commands
        commands.clutch1, commands.clutch2 = state.protection.actuate(state.capacity, self.cal.clutch.max_capacity)
        commands.gear_odd = state.preselected["odd"]
        commands.gear_even = state.preselected["even"]
        commands.engine_torque_max = state.torque_max
        commands.engine_torque_min = state.torque_min
        commands.hold_brake = state.hill_hold.brake(t, state.capacity[state.on_shaft], state.gear, throttle)
        if state.protection_hold:  # a firm hold (the TCU does not know the load); the engine, once the
            # clutch is open, kept from racing
            commands.hold_brake = max(commands.hold_brake, 2.0 * state.hill_hold.holding_torque(grade * view.direction))
            if state.capacity[state.on_shaft] <= 0.0:
                commands.engine_torque_max = min(commands.engine_torque_max, 0.0)
        return commands

    def _shift_sample(self, t: float, m: Measurements, throttle: float, brake: float) -> None:
        """A sample in a shift: braked to a stop or a change of mind may end or turn it; what is left
        follows the engine's power and steps its phase."""
        if not self._braked_to_a_stop(t, m, throttle, brake):
            self._change_of_mind(t, m, throttle, brake)
        shift = self.state.shift  # read again: the calls above may have ended it or begun another
        if shift is None:
            return
        self._follow_power(t, m)
        result = self._apply_shift(t, m)
        if result == NEXT:
            self._enter_shift_phase(t, m, SEQUENCES[shift.kind].index(self.state.phase_name) + 1)
        elif result == DONE:
            self._finish_shift(t, m)

    def _apply(self, t: float, commands: DriveOffCommands, grade: float) -> str | None:
        """Carry out a drive-off phase's commands; the phase it goes to."""
        state = self.state
        on, idle = state.on_shaft, state.idle_shaft
        if commands.select is not None:
            self._select(on, commands.select, t)
        if commands.on_clutch is not None:
            state.capacity[on] = commands.on_clutch
        if commands.idle_clutch is not None:
            state.capacity[idle] = commands.idle_clutch
        if commands.torque_min is not None:
            state.torque_min = commands.torque_min
        if commands.preselect is not None:
            state.preselected[idle] = commands.preselect
            state.preselect_time[idle] = t
        if commands.declutched:
            self.declutch_to_first(t)
        state.protection_hold = commands.protection_hold
        uphill = grade * self.view.direction
        if commands.follow_brake is not None:
            state.hill_hold.follow(t, commands.follow_brake, uphill)
        if commands.hold:
            state.hill_hold.engage(t, uphill)
        return commands.next

    def _apply_shift(self, t: float, m: Measurements) -> str | None:
        """One step of the shift phase under way: its commands carried out; NEXT, DONE or None."""
        state = self.state
        if state.shift_phase is None or state.shift_state is None:  # pragma: no cover - a programming error
            raise AssertionError("TCU: no shift phase under way")
        shift_state = state.shift_state
        commands = state.shift_phase.update(self.view, shift_state, t, m)
        state.capacity[shift_state.off_going] = commands.off_going
        state.capacity[shift_state.on_coming] = commands.on_coming
        if commands.torque_max is not None:
            state.torque_max = commands.torque_max
        if commands.torque_min is not None:
            state.torque_min = commands.torque_min
        return commands.result

    def _go(self, name: str, t: float, m: Measurements) -> None:
        state = self.state
        if name not in TRANSITIONS[state.phase_name]:  # pragma: no cover - a programming error
            raise AssertionError(f"TCU: no transition {state.phase_name} -> {name}")
        state.phase_name = name
        state.phase = DRIVE_OFF_PHASES[name]()
        state.phase.enter(self.view, t, m)

    def _leave_drive_off(self, t: float, m: Measurements, following: str, shift: tuple[int, str] | None) -> None:
        """Into the phase `following` a drive-off phase asked for: a shift (to the gear `shift` names,
        and why) or another drive-off phase."""
        state = self.state
        if following == "shift":
            if shift is None:  # pragma: no cover - a programming error
                raise AssertionError("TCU: a shift without a request")
            self._start_shift(t, m, *shift)
            return
        if state.phase_name == "launch" and following == "drive":
            state.lock_time_s = t if state.lock_time_s is None else state.lock_time_s
            state.gear_since = t
        self._go(following, t, m)

    def _start_shift(self, t: float, m: Measurements, to_gear: int, reason: str, turned: bool = False) -> None:
        state = self.state
        # its power type from the torque the driver asks for; an upshift turned round from a
        # downshift while the engine controller still brings the torque down after a lift (a
        # tip-out under way) from the torque the engine still drives with: a new shift waits for
        # the tip-out, a turned one cannot, and a power-off upshift would pull the engine down
        # against the off-going clutch still passing its drive (the two tie up)
        torque = self.view.driving_torque(m)
        tipping_out = state.demand_falling and m.engine_torque_demand > self.cal.power_on_torque
        if turned and to_gear > state.gear and tipping_out:
            torque = m.engine_torque_demand
        kind = shift_type(state.gear, to_gear, torque, self.cal.power_on_torque)
        state.shift = ShiftRecord(state.gear, to_gear, t, kind, reason=reason, turned=turned)
        self._enter_shift_phase(t, m, 0)

    def _enter_shift_phase(self, t: float, m: Measurements, index: int) -> None:
        view = self.view
        state = self.state
        shift = view.shift_under_way()
        name = SEQUENCES[shift.kind][index]
        state.phase_name = name
        state.shift_phase = SHIFT_PHASES[name]()
        # what the phase knows of its shift, from the shift's type as it is now (a power turn changes it)
        state.shift_state = ShiftState(shift, self.cal.shifts[shift.kind], view.off_going, view.on_coming,
                                      SEQUENCES[shift.kind][-1] == "inertia_phase")
        shift.phases.append((name, t))
        state.shift_phase.enter(view, state.shift_state, t, m)

    def _finish_shift(self, t: float, m: Measurements) -> None:
        state = self.state
        state.capacity[self.view.off_going] = 0.0
        to_gear = self.view.shift_under_way().to_gear
        self._close_shift(t, "completed")
        state.gear = to_gear
        self.schedule.forced_done(state.gear)
        self._back_to_drive(t)

    def _back_to_drive(self, t: float, declutching: bool = False) -> None:
        """A shift is over (done or aborted): in gear, the clutch ramps to its clamp (or, braked to
        a stop, the clutches let go)."""
        state = self.state
        state.gear_since = t
        state.phase_name = AFTER_SHIFT
        state.phase = Drive(declutching)
        state.shift_phase = state.shift_state = None

    def _close_shift(self, t: float, outcome: Outcome) -> None:
        shift = self.view.shift_under_way()
        shift.end_s = t
        shift.outcome = outcome
        self.shifts.append(shift)
        self.state.shift = None

    def _braked_to_a_stop(self, t: float, m: Measurements, throttle: float, brake: float) -> bool:
        """Braked off the pedal in a shift, with the engine in the shift's lower gear already at
        the point where the clutch must let go to keep it above the declutch speed (the car is
        coming to a stop): the shift ends there, aborted, and the drive phase lets both clutches
        go at their smooth rates, the car rolling on in neutral (as after any braked stop; a shift
        carried on would drag the engine below its idle)."""
        view = self.view
        state = self.state
        shift = view.shift_under_way()
        if brake <= 0.0 or throttle > self.cal.drive_off.launch_throttle:
            return False
        lower = min(shift.from_gear, shift.to_gear)
        if lower < 1 or self.schedule.engine_speed_in(m, lower) >= view.declutch_point(m, lower):
            return False
        # the drive phase carries on with the gear whose clutch holds more
        if state.capacity[view.on_coming] > state.capacity[view.off_going]:
            state.gear = shift.to_gear
        self._close_shift(t, "aborted")
        self._back_to_drive(t, declutching=True)
        return True

    def _change_of_mind(self, t: float, m: Measurements, throttle: float, brake: float) -> None:
        """A request that reverses the shift under way: abort it while the on-coming clutch holds
        nothing and the engine still turns with the off-going clutch's shaft, else shift back to
        the gear it came from, from where the shift has got to (an engine that has left that
        shaft's speed is brought back by the reversed shift's inertia phase, not dragged back by
        the off-going clutch closing on it)."""
        view = self.view
        shift = view.shift_under_way()
        request = self.schedule.desired(t, m, throttle, shift.to_gear, shift.start_s, braking=brake > 0.0)
        back = request.gear <= shift.from_gear if shift.upshift else request.gear >= shift.from_gear
        if not back or request.gear == shift.to_gear:
            return
        handed_over = self.state.capacity[view.on_coming] > 0.0
        if not handed_over and abs(view.slip(m, view.off_going)) < self.cal.clutch.slip_detect:
            # nothing handed over yet: the off-going clutch simply stays (drive ramps it to its clamp)
            self._close_shift(t, "aborted")
            self._back_to_drive(t)
            return
        old_from = shift.from_gear
        self._close_shift(t, "redirected")
        self.state.gear = shift.to_gear
        self._start_shift(t, m, old_from, f"change of mind ({request.reason})", turned=True)

    POWER_OFF_TO_ON: ClassVar[float] = 2.0  # a power-off shift turns power-on above this many times the power-on torque

    def _follow_power(self, t: float, m: Measurements) -> None:
        """A shift whose engine torque has changed sign turns into the other power type of its
        direction where its clutches could no longer do their part, as production TCUs do, and
        carries on from that type's inertia phase:

        - a power-off downshift the driver tips into: the on-coming clutch can pull a dragging
          engine up, not hold a driving one back; the off-going clutch, its gear still in, holds
          the engine's flare to the new speed as in a power-on downshift;
        - a power-on upshift lifted off in its torque phase: the on-coming clutch can pass on a
          driving engine's torque, not a dragging one's; the off-going clutch lets the engine fall
          to the new speed as in a power-off upshift;
        - a power-off upshift the driver tips into before the engine has fallen to the new speed:
          a driving engine does not fall on its own, the on-coming clutch must pull it down while
          passing its torque on, as in a power-on upshift's inertia phase (its torque cut, its
          lock-up handing the inertia torque over), not hold it at synchronism for a handover.

        The other phases carry either sign: the on-coming clutch of a power-on upshift's inertia
        phase pulls the engine down whatever its torque, and a power-on downshift's engine is
        asked for its flare (rev matching)."""
        state = self.state
        shift = self.view.shift_under_way()
        demand = self.view.driving_torque(m)
        kind: ShiftKind
        if shift.kind == "power_off_downshift" and demand > self.POWER_OFF_TO_ON * self.cal.power_on_torque:
            kind = "power_on_downshift"
        elif shift.kind == "power_on_upshift" and state.phase_name == "torque_phase" and demand < 0.0:
            kind = "power_off_upshift"
        elif shift.kind == "power_off_upshift" and state.phase_name == "inertia_phase" \
                and demand > self.POWER_OFF_TO_ON * self.cal.power_on_torque:
            kind = "power_on_upshift"
        else:
            return
        # (the phase under way is the shift's last begun)
        shift.conversions.append({"time_s": t, "from": shift.kind, "to": kind, "phase": shift.phases[-1][0]})
        shift.kind = kind
        shift.turned = True
        self._enter_shift_phase(t, m, SEQUENCES[kind].index("inertia_phase"))

    def records(self) -> list[ShiftSummary]:
        """Every shift so far, the one under way included."""
        done = [record.summary() for record in self.shifts]
        if self.state.shift is not None:
            done.append(self.state.shift.summary())
        return done

    @property
    def refusals(self) -> list[dict]:
        """Requests the TCU refused (a forced downshift that would over-rev the engine), with why."""
        return self.schedule.refusals
