"""The controller's view (`TcuView`): what the phases read of the TCU, and what the engine
controller and the run-time monitor read of it as a report. It holds the calibration, the sample
step, the mode, the shift schedule and the TCU's state record, and computes from them and the
measurements what every phase needs: shaft speeds and slips, the clamp and smooth rates, ramps,
the preselection rule, synchronizer and lock detection, the declutch point, the launch speed.
Nothing here writes: the state machine (tcu.py) applies what the phases return.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration
from dct_cosim.control.drive_off import KMH
from dct_cosim.control.phase import ControllerView, TcuReport
from dct_cosim.control.schedule import ShiftSchedule
from dct_cosim.control.shift_record import ShiftRecord
from dct_cosim.control.state import Commands, TcuState
from dct_cosim.gearbox import Shaft, shaft_of

SYNC_BRIDGE = 300 * math.pi / 30  # rad/s a rolling car's synchronizer is given to bridge unasked


class TcuView(ControllerView, TcuReport):
    """The TCU's state and calibration as the phases, the engine controller and the monitor read
    them (`phase.ControllerView` and `phase.TcuReport` are the read-only faces mypy holds them to:
    traits, whose members a compiled phase reads as directly as the view's own)."""

    def __init__(self, calibration: Calibration, step: float, mode: str, schedule: ShiftSchedule,
                 state: TcuState) -> None:
        self._cal = calibration
        self._step = step
        self._mode = mode
        self._schedule = schedule
        self.state = state

    # -- what the view was made with --------------------------------------------------------
    @property
    def cal(self) -> Calibration:
        return self._cal

    @property
    def step(self) -> float:
        return self._step

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def schedule(self) -> ShiftSchedule:
        return self._schedule

    # -- the state, read-only ---------------------------------------------------------------
    @property
    def gear(self) -> int:
        return self.state.gear

    @property
    def on_shaft(self) -> Shaft:
        return self.state.on_shaft

    @property
    def idle_shaft(self) -> Shaft:
        return self.state.idle_shaft

    @property
    def gear_since(self) -> float:
        return self.state.gear_since

    @property
    def capacity(self) -> Mapping[Shaft, float]:
        return self.state.capacity

    @property
    def preselected(self) -> Mapping[Shaft, int]:
        return self.state.preselected

    @property
    def last_throttle(self) -> float:
        return self.state.last_throttle

    @property
    def demand_falling(self) -> bool:
        return self.state.demand_falling

    @property
    def shift(self) -> ShiftRecord | None:
        return self.state.shift

    @property
    def commands(self) -> Commands:
        return self.state.commands

    # -- what the phases share ------------------------------------------------------------
    @property
    def off_going(self) -> Shaft:
        return shaft_of(self.shift_under_way().from_gear)

    @property
    def on_coming(self) -> Shaft:
        return shaft_of(self.shift_under_way().to_gear)

    def shift_under_way(self) -> ShiftRecord:
        """The shift under way (only called in one)."""
        if self.state.shift is None:  # pragma: no cover - a programming error
            raise AssertionError("TCU: no shift under way")
        return self.state.shift

    @property
    def direction(self) -> float:
        """+1 in a forward gear, -1 in reverse: the sign of the car's speed when driven."""
        return -1.0 if self.state.gear < 0 else 1.0

    def shaft_speed(self, m: Measurements, shaft: Shaft) -> float:
        return m.solid_shaft_speed if shaft == "odd" else m.hollow_shaft_speed

    def slip(self, m: Measurements, shaft: Shaft) -> float:
        return m.clutch1_slip_speed if shaft == "odd" else m.clutch2_slip_speed

    def clutch_torque(self, m: Measurements, shaft: Shaft) -> float:
        return m.clutch1_torque if shaft == "odd" else m.clutch2_torque

    def shaft_acceleration(self, m: Measurements, gear: int) -> float:
        """How fast the clutch shaft of `gear` speeds up with the car (rad/s2, from the measured
        vehicle acceleration)."""
        return self.direction * m.vehicle_acceleration / self.cal.tire_radius * abs(self.cal.overall_ratio(gear))

    def driving_torque(self, m: Measurements) -> float:
        """The engine torque the driver asks for (N.m): what the engine controller reports, but none
        above zero off the pedal (the idle governor's torque is no power-on shift)."""
        pressed = self.state.last_throttle > self.cal.drive_off.launch_throttle
        return m.engine_torque_demand if pressed else min(m.engine_torque_demand, 0.0)

    def stopped(self, m: Measurements) -> bool:
        return abs(m.vehicle_speed) < self.cal.drive_off.standstill_kmh * KMH

    def reference_torque(self, m: Measurements) -> float:
        """The torque the shift tables are ratios of: |engine torque|, at least the power-on threshold."""
        return max(abs(m.engine_torque), self.cal.power_on_torque)

    def clamp_capacity(self, m: Measurements) -> float:
        clutch = self.cal.clutch
        torque = max(abs(m.engine_torque), m.engine_torque_demand)
        return min(clutch.max_capacity, clutch.clamp_margin * torque + clutch.clamp_offset)

    def ramped(self, shaft: Shaft, target: float) -> float:
        """A clutch's capacity moved from where it is towards `target` at the clamp rate."""
        step = self.cal.clutch.clamp_rate * self.step
        current = self.state.capacity[shaft]
        return min(target, current + step) if target > current else max(target, current - step)

    def preselection(self, shaft: Shaft, gear: int, t: float, for_shift: bool = False) -> int | None:
        """`gear` if it is to be selected now on the idle `shaft`, else None: a preselection made
        for where the car is heading stands at least its hold time (no flip-flop), waits while the
        engine's torque is changing (the synchronizer's jolt would add to the wheels' taking up
        the change), and after a shift the gear just left stays that long too (its synchronizer
        would jolt the car as the shift settles); one a shift needs is made at once."""
        if self.state.preselected[shaft] == gear or t - self.state.gear_since < self.cal.sync.after_shift_s:
            return None  # (the lock-up of the shift just done settles first)
        held = t - max(self.state.preselect_time[shaft], self.state.gear_since) < self.cal.schedule.preselect_hold_s
        if (held or self.state.demand_moving) and not for_shift and self.state.preselected[shaft] != 0:
            return None
        return gear

    def synchronized(self, m: Measurements, shaft: Shaft, t: float) -> bool:
        """Has the gear selected on `shaft` been synchronous for the settle time (the sleeve
        through the dog teeth, the synchronizer's own jolt over)?"""
        slip = m.sync_odd_slip_speed if shaft == "odd" else m.sync_even_slip_speed
        since = max(self.state.preselect_time[shaft], self.state.unsynchronized_at[shaft])
        return t - since >= self.cal.sync.settle_s and abs(slip) < self.cal.sync.slip

    def anti_stall(self, capacity: float, m: Measurements) -> float:
        """The clutch lets go of an engine pulled down towards stall (below the anti-stall speed
        its capacity falls to nothing over 150 rpm)."""
        drive_off = self.cal.drive_off
        if m.engine_speed >= drive_off.anti_stall_speed:
            return capacity
        floor = drive_off.anti_stall_speed - 150 * math.pi / 30
        return capacity * max(0.0, (m.engine_speed - floor) / (drive_off.anti_stall_speed - floor))

    def smooth_rate(self, gear: int) -> float:
        """N.m/s: how fast a clutch of `gear` may change its torque for the wheels' torque to change
        at the jerk target."""
        cal = self.cal
        ratio = abs(cal.overall_ratio(gear)) if gear else 1.0
        return cal.jerk_target * cal.tire_radius * cal.drive_off.vehicle_mass / ratio

    def released(self, shaft: Shaft) -> float:
        """A clutch's capacity let go from where it is, no faster than the smooth rate of its gear."""
        if self.state.capacity[shaft] > 0.0:
            rate = self.smooth_rate(self.state.preselected[shaft])
            return max(self.state.capacity[shaft] - rate * self.step, 0.0)
        return self.state.capacity[shaft]

    def declutch_point(self, m: Measurements, gear: int | None = None) -> float:
        """The engine speed at which the clutches that are to let go of a slowing car in `gear`
        (None: the gear it is in) begin to, so that the engine is still at the declutch speed when
        they have (the engine falls with the car while they let go at the smooth rate)."""
        gear = self.state.gear if gear is None else gear
        falling = max(-self.direction * m.vehicle_acceleration, 0.0) / self.cal.tire_radius \
            * abs(self.cal.overall_ratio(gear))
        letting_go = max(self.state.capacity.values()) / self.smooth_rate(gear)
        return self.cal.drive_off.declutch_speed + falling * letting_go

    def drive_off_selection(self, m: Measurements, gear: int, needed: bool) -> int | None:
        """With its clutch open, what to select on the shaft of `gear` (the car's) to bring that
        gear onto it, None where the selection stays: the gear at once if it is `needed` (a clutch
        is to take it up) or the car stands, else once its synchronizer has no more than
        SYNC_BRIDGE to bridge (a shaft spun up or down by more would jolt the rolling car); until
        then neutral, so no other gear drags on the car."""
        shaft = shaft_of(gear)
        if self.state.preselected[shaft] == gear:
            return None
        geared = m.output_shaft_speed * self.cal.overall_ratio(gear)
        selection = gear if needed or self.stopped(m) or abs(geared - self.shaft_speed(m, shaft)) < SYNC_BRIDGE else 0
        return selection if self.state.preselected[shaft] != selection else None

    def drive_off_gear(self, m: Measurements, throttle: float) -> int:
        """The gear to drive off or re-engage in: reverse stays reverse; forwards the gear the
        schedule gives the speed and the pedal (1st from a stop or rolling backwards)."""
        if self.state.gear < 0:
            return self.state.gear
        return self.schedule.gear_for(m, throttle) if m.vehicle_speed > 0.0 else 1

    def in_gear(self, m: Measurements, t: float) -> bool:
        """Is the gear the car is in selected on its shaft and its synchronizer engaged?"""
        state = self.state
        return state.preselected[state.on_shaft] == state.gear and self.synchronized(m, state.on_shaft, t)

    def engage(self, capacity: float, m: Measurements, t: float) -> tuple[float, bool]:
        """The capacity a drive-off phase may give its clutch, and whether the brakes must hold the
        car: none until its gear is in, never more than the anti-stall leaves; a clutch the
        protection takes over (its estimate past the protection temperature) locks if its shaft
        turns at least at the declutch speed (the engine can drive the car from there), else lets
        go at the clamp rate while the brakes hold the car."""
        shaft = self.state.on_shaft
        if not self.in_gear(m, t) or abs(self.shaft_speed(m, shaft)) > self.cal.schedule.over_speed:
            return 0.0, False  # (a shaft the wheels spin past the engine's over-speed takes no clutch)
        if self.state.protection.protecting[shaft] and capacity > 0.0:
            current = self.state.capacity[shaft]
            if abs(self.shaft_speed(m, shaft)) < self.cal.drive_off.declutch_speed:
                return self.anti_stall(max(current - self.cal.clutch.clamp_rate * self.step, 0.0), m), True
            # lock: the clutch to its limit, the slip ends fast
            capacity = min(self.cal.clutch.max_capacity, current + self.cal.clutch.clamp_rate * self.step)
        return self.anti_stall(capacity, m), False

    def launch_speed(self, throttle: float, m: Measurements) -> float:
        """The engine speed a launch slips at for the pedal; once the car is on its way, lowered
        towards the table's lowest as the clutch's estimate rises past its warning temperature
        (less slip power; a car held on a grade keeps the engine speed that gives it the torque)."""
        table = self.cal.drive_off.launch_speed
        speed = table(throttle)
        if self.stopped(m) or self.direction * m.vehicle_speed < 0.0:
            return speed
        return speed - self.state.protection.level(self.state.on_shaft) * (speed - table(0.0))

    def next_gear_towards(self, gear: int) -> int:
        """The gear to shift to next on the way to `gear`: itself if it sits on the other shaft,
        else the gear next to it on the other shaft (6-4 goes through 5)."""
        if gear == self.state.gear or gear < 1 or self.state.gear < 1:
            return self.state.gear
        return gear if shaft_of(gear) != self.state.on_shaft else gear + (1 if gear < self.state.gear else -1)

    def driving_gear(self) -> int:
        """The gear through which the engine drives the wheels with its clutch holding (in a shift
        the lower of the two), 0 while a drive-off phase lets the clutch slip or stay open."""
        state = self.state
        if state.shift is not None:
            return min(state.shift.from_gear, state.shift.to_gear)
        return state.gear if state.phase_name == "drive" else 0

    def believed_gear(self, shaft: Shaft) -> int:
        """The gear the TCU takes to be engaged on `shaft`: in a shift the gear it comes from on the
        off-going shaft and the one it goes to on the on-coming shaft, else the gear the car is in
        on its shaft and the preselection on the idle one."""
        state = self.state
        if state.shift is not None:
            if shaft == self.off_going:
                return state.shift.from_gear
            if shaft == self.on_coming:
                return state.shift.to_gear
        return state.gear if shaft == state.on_shaft else state.preselected[shaft]
