"""The TCU's state between samples as one record (`TcuState`), and the commands it sends
(`Commands`). The state machine (tcu.py) is the only writer; the phases read it through the
controller's view (view.py) and return commands, the engine controller and the monitor read it
through the same view as a report.

Sign conventions: clutch capacities in N.m (>= 0); gear 0 is neutral, -1 reverse; odd gears (1,
3, 5, R) on the solid shaft behind CL1, even gears on the hollow shaft behind CL2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dct_cosim.control.calibration import Calibration
from dct_cosim.control.drive_off import DRIVE_OFF_PHASES, DriveOffPhase, HillHold
from dct_cosim.control.phase import NO_TORQUE_LIMIT, NO_TORQUE_REQUEST
from dct_cosim.control.protection import ClutchProtection
from dct_cosim.control.shift_record import ShiftRecord, ShiftState
from dct_cosim.control.shifts import Handover, InertiaPhase, TorquePhase
from dct_cosim.gearbox import Shaft, other_shaft, shaft_of


@dataclass(init=False)
class Commands:
    """What the TCU sends to the plant each step."""

    clutch1: float = 0.0
    clutch2: float = 0.0
    gear_odd: int = 1
    gear_even: int = 0
    engine_torque_max: float = NO_TORQUE_LIMIT   # torque intervention (spark retard): deliver at most this
    engine_torque_min: float = -NO_TORQUE_LIMIT  # torque request (throttle blip): deliver at least this
    hold_brake: float = 0.0                      # hill hold: wheel brake torque added to the driver's

    def __init__(self, clutch1: float = 0.0, clutch2: float = 0.0, gear_odd: int = 1, gear_even: int = 0,
                 engine_torque_max: float = NO_TORQUE_LIMIT, engine_torque_min: float = -NO_TORQUE_LIMIT,
                 hold_brake: float = 0.0) -> None:
        # written out, not generated: mypyc compiles it (a dataclass's own __init__ runs interpreted)
        self.clutch1 = clutch1
        self.clutch2 = clutch2
        self.gear_odd = gear_odd
        self.gear_even = gear_even
        self.engine_torque_max = engine_torque_max
        self.engine_torque_min = engine_torque_min
        self.hold_brake = hold_brake


class TcuState:
    """Everything the TCU carries from one sample to the next: the gear and its shafts, each
    clutch's capacity and each shaft's selection, the engine torque requests, the pedal and torque
    demand as last seen, the phase under way (a drive-off phase, and in a shift its record, phase
    and what that phase knows), the hill hold and the clutch heat estimate, the last commands."""

    def __init__(self, calibration: Calibration, step: float, start_gear: int = 1, start_phase: str = "creep",
                 idle_gear: int | None = None) -> None:
        self.gear = start_gear
        self.gear_since = 0.0                  # s, when the car came into its gear
        self.capacity: dict[Shaft, float] = {"odd": 0.0, "even": 0.0}  # N.m, as last commanded
        self.preselected: dict[Shaft, int] = {"odd": 0, "even": 0}     # each shaft's selection
        self.preselected[shaft_of(start_gear)] = start_gear
        if idle_gear is None:
            idle_gear = 2 if start_gear == 1 else 0
        if idle_gear:
            self.preselected[shaft_of(idle_gear)] = idle_gear
        self.preselect_time: dict[Shaft, float] = {"odd": -math.inf, "even": -math.inf}  # s, each selection made
        self.unsynchronized_at: dict[Shaft, float] = {"odd": -math.inf, "even": -math.inf}  # s, last slipped
        self.torque_max, self.torque_min = NO_TORQUE_LIMIT, NO_TORQUE_REQUEST  # N.m, the engine requests
        self.last_throttle, self.pedal_rate = 0.0, 0.0  # the pedal last sample, its low-passed rate (1/s)
        self.last_demand = 0.0        # N.m, the engine controller's torque demand last sample
        self.demand_falling = False   # that demand still coming down (a tip-out under way)
        self.demand_moving = False    # ... or going up or down
        self.protection_hold = False  # a drive-off phase's hot clutch lets the brakes hold the car
        self.lock_time_s: float | None = None  # when the launch locked up
        self.hill_hold = HillHold(calibration)
        self.protection = ClutchProtection(calibration.protection, step, calibration.engine_inertia,
                                           fade=calibration.friction_fade)
        self.shift: ShiftRecord | None = None  # the shift under way
        self.shift_phase: TorquePhase | InertiaPhase | Handover | None = None  # its phase
        self.shift_state: ShiftState | None = None  # what that phase knows of the shift
        self.commands = Commands(gear_odd=self.preselected["odd"], gear_even=self.preselected["even"])
        if start_phase == "drive":
            self.capacity[shaft_of(start_gear)] = calibration.clutch.max_capacity
        self.phase_name = start_phase
        self.phase: DriveOffPhase = DRIVE_OFF_PHASES[start_phase]()  # the drive-off phase (drive during a shift)
        self.entered = False  # the first phase's entry made (at the first sample)

    @property
    def gear(self) -> int:
        """The gear the car is in; setting it sets the shafts too (read at every step)."""
        return self._gear

    @gear.setter
    def gear(self, gear: int) -> None:
        self._gear = gear
        self.on_shaft: Shaft = shaft_of(gear)  # the shaft of the gear the car is in
        self.idle_shaft: Shaft = other_shaft(self.on_shaft)
