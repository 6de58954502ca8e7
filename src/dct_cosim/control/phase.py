"""What every phase of the TCU shares: the read-only view of the controller a phase is given
(`ControllerView`: the calibration, the clutch capacities the last step commanded, the
measurement helpers) and the lock-up detector a phase keeps as its own state.

A phase is a small object with its own state (timers, PIDs, what it remembered at entry); its
`update` takes that state, the view and the measurements and returns commands (a record); the
controller applies them. A phase never writes into the controller: the view's members are
read-only (mypy checks it).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mypy_extensions import trait

from dct_cosim.contract import Measurements
from dct_cosim.control.calibration import Calibration
from dct_cosim.control.schedule import ShiftSchedule
from dct_cosim.gearbox import Shaft

if TYPE_CHECKING:  # (the TCU's records; only their types are read here)
    from dct_cosim.control.shift_record import ShiftRecord
    from dct_cosim.control.state import Commands

NO_TORQUE_LIMIT = 1000.0  # N.m: an engine torque limit that never acts (the FMU input range)
NO_TORQUE_REQUEST = -NO_TORQUE_LIMIT  # N.m: an engine torque request that asks nothing


@dataclass(init=False, slots=True)
class DriverInputs:
    """The driver's side of a TCU sample."""

    throttle: float           # the accelerator pedal, 0..1
    brake: float              # N.m at the wheels, the driver's braking
    grade: float              # rise over run, the inclination sensor
    pedal_rate: float = 0.0   # 1/s, the pedal's rate, low-passed

    def __init__(self, throttle: float, brake: float, grade: float, pedal_rate: float = 0.0) -> None:
        # written out, not generated: mypyc compiles it (a dataclass's own __init__ runs interpreted)
        self.throttle = throttle
        self.brake = brake
        self.grade = grade
        self.pedal_rate = pedal_rate


@trait
class TcuReport:
    """What the engine controller and the run-time monitor read of the TCU: the calibration, the
    shift under way, the commands it sent, the gear it drives in and believes each shaft in."""

    @property
    @abstractmethod
    def cal(self) -> Calibration: ...

    @property
    @abstractmethod
    def shift(self) -> ShiftRecord | None: ...

    @property
    @abstractmethod
    def commands(self) -> Commands: ...

    @abstractmethod
    def driving_gear(self) -> int: ...

    @abstractmethod
    def believed_gear(self, shaft: Shaft) -> int: ...


@trait
class ControllerView:
    """What a phase may read of the controller."""

    @property
    @abstractmethod
    def cal(self) -> Calibration: ...

    @property
    @abstractmethod
    def step(self) -> float: ...

    @property
    @abstractmethod
    def capacity(self) -> Mapping[Shaft, float]: ...  # N.m, each shaft's clutch as last commanded

    @property
    @abstractmethod
    def schedule(self) -> ShiftSchedule: ...

    @property
    @abstractmethod
    def last_throttle(self) -> float: ...

    @property
    @abstractmethod
    def gear(self) -> int: ...

    @property
    @abstractmethod
    def on_shaft(self) -> Shaft: ...

    @property
    @abstractmethod
    def idle_shaft(self) -> Shaft: ...

    @property
    @abstractmethod
    def mode(self) -> str: ...

    @property
    @abstractmethod
    def demand_falling(self) -> bool: ...

    @property
    @abstractmethod
    def gear_since(self) -> float: ...

    @property
    @abstractmethod
    def preselected(self) -> Mapping[Shaft, int]: ...

    @abstractmethod
    def shaft_speed(self, m: Measurements, shaft: Shaft) -> float: ...

    @abstractmethod
    def slip(self, m: Measurements, shaft: Shaft) -> float: ...

    @abstractmethod
    def clutch_torque(self, m: Measurements, shaft: Shaft) -> float: ...  # N.m the shaft's clutch passes

    @abstractmethod
    def shaft_acceleration(self, m: Measurements, gear: int) -> float: ...

    @abstractmethod
    def stopped(self, m: Measurements) -> bool: ...

    @abstractmethod
    def reference_torque(self, m: Measurements) -> float: ...

    @abstractmethod
    def clamp_capacity(self, m: Measurements) -> float: ...

    @abstractmethod
    def smooth_rate(self, gear: int) -> float: ...

    @abstractmethod
    def declutch_point(self, m: Measurements, gear: int | None = None) -> float: ...

    @abstractmethod
    def drive_off_gear(self, m: Measurements, throttle: float) -> int: ...

    @abstractmethod
    def drive_off_selection(self, m: Measurements, gear: int, needed: bool) -> int | None: ...

    @abstractmethod
    def engage(self, capacity: float, m: Measurements, t: float) -> tuple[float, bool]: ...

    @abstractmethod
    def launch_speed(self, throttle: float, m: Measurements) -> float: ...

    @abstractmethod
    def next_gear_towards(self, gear: int) -> int: ...

    @abstractmethod
    def synchronized(self, m: Measurements, shaft: Shaft, t: float) -> bool: ...

    @abstractmethod
    def preselection(self, shaft: Shaft, gear: int, t: float, for_shift: bool = False) -> int | None: ...

    @abstractmethod
    def released(self, shaft: Shaft) -> float: ...

    @abstractmethod
    def ramped(self, shaft: Shaft, target: float) -> float: ...


class LockTimer:
    """A clutch counts as locked once its slip has stayed below the lock slip for the hold time."""

    def __init__(self) -> None:
        self.held_s = 0.0

    def locked(self, view: ControllerView, slip: float) -> bool:
        clutch = view.cal.clutch
        if abs(slip) < clutch.lock_slip:
            self.held_s += view.step
        else:
            self.held_s = 0.0
        return self.held_s >= clutch.lock_hold_s
