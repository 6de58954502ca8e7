"""The run-time monitor beside the transmission controller: invariants that no run may break,
checked at every communication step against what the plant measures. The first violation fails
the run (status `failed`, its reason and time); a wrong run never says `ok`.

    gear          the gear the controller believes on a shaft whose clutch carries torque is the
                  one it selects there, and the shaft turns at that gear's ratio to the output shaft
    launch gear   outside shifts no clutch slips to drive the car off in a gear above 2nd (unless
                  the scenario starts the car in such a gear)
    clutch heat   no facing above the calibration's temperature limit, no engagement that puts more
                  slip energy into a clutch than the calibration allows
    shift time    no shift runs past the calibration's time limit
    tie-up        the two clutches never carry opposite torque beyond the calibration's tie-up limit
    over-rev      only the wheels may drive the engine past its rev limiter, and not far
    lugging       no clutch that carries torque holds the engine below the calibration's lug
                  speed (locked, or slipping with the engine the faster) for longer than its lug
                  time (the car bucks, the engine nears stall)
    energy        the plant's energy account closes (engine work = losses + stored energy)

A stall is the plant's own failure (the master ends the run on it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration
from dct_cosim.control.drive_off import LAUNCH_GEARS
from dct_cosim.control.phase import TcuReport
from dct_cosim.gearbox import Shaft

RPM = math.pi / 30
CARRYING_NM = 5.0          # a clutch commanded at least this much carries torque
MOVING_RAD_S = 2.0         # output shaft speed above which the gear's ratio is checked
RATIO_TOLERANCE = 0.03     # share of the gear's speed the shaft may be off (compliance, ringing) ...
RATIO_SLACK_RAD_S = 5.0    # ... plus this
OVER_REV_MARGIN = 200 * RPM  # rad/s above the rev limiter that only the wheels can drive the engine to
ENERGY_TOLERANCE = 1e-4    # share of the throughput the energy account may be open by
ENERGY_MIN_THROUGHPUT_J = 100.0  # below this the account's ratio means nothing yet
ENERGY_EVERY = 10          # steps between two checks of the energy account (it moves slowly)


class InvariantViolation(Exception):
    """A run broke an invariant; the message says which, where and when."""


@dataclass
class Engagement:
    """One clutch's slipping engagement: the slip energy it had when it began."""

    start_s: float
    start_loss: float


class Monitor:
    """Checks the invariants of the module docstring after every step (`check`)."""

    def __init__(self, calibration: Calibration, launch_gears: tuple[int, ...] = LAUNCH_GEARS,
                 rev_limit: float | None = None) -> None:
        self.cal = calibration
        self.launch_gears = launch_gears
        self.rev_limit = rev_limit
        self.engagements: dict[str, Engagement | None] = {"odd": None, "even": None}
        self.energy_start: tuple[float, ...] | None = None
        self.count = 0
        self.lugged_since: float | None = None
        # the limits, read at every step
        self.facing_limit = calibration.limits.facing_temperature
        self.shift_limit = calibration.shift_time_limit_s
        self.tie_up_limit = calibration.limits.tie_up_Nm
        self.engine_limit = rev_limit + OVER_REV_MARGIN if rev_limit is not None else math.inf
        self.ratios = {gear: calibration.overall_ratio(gear) for gear in calibration.gear_ratios}
        self.slip_detect = calibration.clutch.slip_detect
        self.lock_slip = calibration.clutch.lock_slip
        self.drive_off_speed = calibration.drive_off.anti_stall_speed
        self.lug_speed = calibration.limits.lug_speed
        self.lug_s = calibration.limits.lug_s

    def check(self, t: float, report: TcuReport, m: Measurements) -> None:
        """Raise InvariantViolation naming the first invariant the state at `t` breaks."""
        commands = report.commands
        if commands.clutch1 >= CARRYING_NM:
            self._carrying(t, report, m, "odd", commands.clutch1, commands.gear_odd)
        else:
            self.engagements["odd"] = None
        if commands.clutch2 >= CARRYING_NM:
            self._carrying(t, report, m, "even", commands.clutch2, commands.gear_even)
        else:
            self.engagements["even"] = None
        if m.clutch1_temperature > self.facing_limit or m.clutch2_temperature > self.facing_limit:
            self._heat(t, m)
        if report.shift is not None and t - report.shift.start_s > self.shift_limit:
            self._shift_time(t, report)
        first, second = m.clutch1_torque, m.clutch2_torque
        if first * second < 0.0 and min(abs(first), abs(second)) > self.tie_up_limit:
            raise InvariantViolation(
                f"tie-up: at t={t:.3f} s the clutches carry opposite torques ({first:.0f} and {second:.0f} N.m; "
                f"limit {self.tie_up_limit:g} N.m)")
        if m.engine_speed > self.engine_limit:
            raise InvariantViolation(
                f"over-rev: at t={t:.3f} s the engine turns at {m.engine_speed / RPM:.0f} rpm (rev limit "
                f"{(self.rev_limit or 0.0) / RPM:.0f} rpm): the wheels drove it")
        if m.engine_speed < self.lug_speed and self._holding_down(commands, m):
            self._lugging(t, m)
        else:
            self.lugged_since = None
        self.count += 1
        if self.count == ENERGY_EVERY:
            self.count = 0
            self.check_energy(t, m)

    def _carrying(self, t: float, report: TcuReport, m: Measurements, shaft: Shaft, capacity: float,
                  selected: int) -> None:
        """The invariants of a shaft whose clutch carries torque: its gear, the drive-off gear, the
        engagement's slip energy."""
        believed = report.believed_gear(shaft)
        if believed != selected:
            raise InvariantViolation(
                f"gear: at t={t:.3f} s the controller believes gear {believed} on the {shaft} shaft, whose "
                f"clutch it commands to {capacity:.0f} N.m, but selects gear {selected} there")
        odd = shaft == "odd"
        shaft_speed = m.solid_shaft_speed if odd else m.hollow_shaft_speed
        output = m.output_shaft_speed
        if believed != 0 and abs(output) > MOVING_RAD_S:
            geared = output * self.ratios[believed]
            if abs(shaft_speed - geared) > RATIO_TOLERANCE * abs(geared) + RATIO_SLACK_RAD_S:
                raise InvariantViolation(
                    f"gear: at t={t:.3f} s the {shaft} shaft turns at {shaft_speed / RPM:.0f} rpm, but in gear "
                    f"{believed}, which the controller believes engaged, it would turn at {geared / RPM:.0f} rpm")
        slip = m.clutch1_slip_speed if odd else m.clutch2_slip_speed
        # driving the car off: the engine faster than a shaft it could not be locked to (it would stall)
        if (slip if believed >= 0 else -slip) > self.slip_detect and abs(shaft_speed) < self.drive_off_speed \
                and report.shift is None and believed not in self.launch_gears:
            raise InvariantViolation(
                f"launch gear: at t={t:.3f} s the {shaft} clutch slips ({slip / RPM:.0f} rpm) to drive the car "
                f"off in gear {believed} (shaft at {shaft_speed / RPM:.0f} rpm)")
        self._engagement(t, shaft, m, slipping=abs(slip) > self.slip_detect or abs(slip) >= self.lock_slip)

    def _engagement(self, t: float, shaft: Shaft, m, slipping: bool) -> None:
        """Follow a clutch's slipping engagement; one that takes more slip energy than allowed fails."""
        loss = m.clutch1_loss if shaft == "odd" else m.clutch2_loss
        engagement = self.engagements[shaft]
        if not slipping:
            self.engagements[shaft] = None
            return
        if engagement is None:
            self.engagements[shaft] = Engagement(t, loss)
            return
        energy = loss - engagement.start_loss
        if energy > self.cal.limits.engagement_energy_J:
            clutch = "clutch1" if shaft == "odd" else "clutch2"
            raise InvariantViolation(
                f"clutch heat: at t={t:.3f} s {clutch} has taken {energy / 1e3:.0f} kJ of slip energy in one "
                f"engagement since t={engagement.start_s:.3f} s (limit {self.cal.limits.engagement_energy_J / 1e3:.0f}"
                f" kJ)")

    def _holding_down(self, commands, m) -> bool:
        """Does a clutch that carries torque hold the engine to its shaft (slip below the lock slip)
        or drag it down towards it (the engine the faster: a braked stop declutching too late)?"""
        return (commands.clutch1 >= CARRYING_NM and m.clutch1_slip_speed > -self.lock_slip
                or commands.clutch2 >= CARRYING_NM and m.clutch2_slip_speed > -self.lock_slip)

    def _lugging(self, t: float, m) -> None:
        if self.lugged_since is None:
            self.lugged_since = t
        if t - self.lugged_since > self.lug_s:
            raise InvariantViolation(
                f"lugging: at t={t:.3f} s a clutch has held the engine down at {m.engine_speed / RPM:.0f} rpm "
                f"since t={self.lugged_since:.3f} s (lug speed {self.lug_speed / RPM:.0f} rpm for at most "
                f"{self.lug_s:g} s)")

    def _heat(self, t: float, m) -> None:
        limit = self.cal.limits.facing_temperature
        for clutch, temperature in (("clutch1", m.clutch1_temperature), ("clutch2", m.clutch2_temperature)):
            if temperature > limit:
                raise InvariantViolation(
                    f"clutch heat: at t={t:.3f} s the {clutch} facing is at {temperature - 273.15:.0f} degC (limit "
                    f"{limit - 273.15:.0f} degC)")

    def _shift_time(self, t: float, report: TcuReport) -> None:
        shift = report.shift
        limit = self.cal.shift_time_limit_s
        if shift is not None and t - shift.start_s > limit:
            raise InvariantViolation(
                f"shift time: shift {shift.from_gear}-{shift.to_gear} started at t={shift.start_s:.3f} s has not "
                f"completed at t={t:.3f} s (time limit {limit:g} s)")

    def check_energy(self, t: float, m) -> None:
        """The energy account since the first check: engine work = dissipated + stored change."""
        dissipated = m.sync_loss + m.gearbox_loss + m.damper_loss + m.road_loss + m.brake_loss + m.heat_to_ambient
        account = (m.engine_work, dissipated, m.stored_energy + m.heat_stored)
        if self.energy_start is None:
            self.energy_start = account
            return
        work, dissipated, stored = (now - then for now, then in zip(account, self.energy_start, strict=True))
        throughput = max(abs(work), dissipated, abs(stored))
        imbalance = work - dissipated - stored
        if throughput > ENERGY_MIN_THROUGHPUT_J and abs(imbalance) > ENERGY_TOLERANCE * throughput:
            raise InvariantViolation(
                f"energy: at t={t:.3f} s the plant's energy account is open by {imbalance:.3g} J "
                f"({imbalance / throughput:.1e} of the throughput {throughput:.3g} J)")
