"""A shift as the TCU keeps it: its phases in the order of its type (`SEQUENCES`), its record
(`ShiftRecord`, filled in as it happens and logged), what a shift phase knows of it
(`ShiftState`) and what a shift phase commands (`ShiftCommands`, NEXT or DONE once its exit
condition holds). The phases themselves are in shifts.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, TypedDict

from dct_cosim.control.calibration import ShiftKind, ShiftType
from dct_cosim.gearbox import Shaft

NEXT, DONE = "next", "done"
Outcome = Literal["completed", "redirected", "aborted"]

PhaseName = Literal["torque_phase", "inertia_phase", "handover"]



class PhaseStart(TypedDict):
    """A phase of a shift and when it began."""

    phase: PhaseName
    start_s: float


# a power turn: when, from which shift type to which, in which phase (JSON keys; "from" is a keyword)
PowerTurn = TypedDict("PowerTurn", {"time_s": float, "from": ShiftKind, "to": ShiftKind, "phase": PhaseName})


class ShiftSummary(TypedDict):
    """A shift as the run's result and metrics.json keep it (the metrics add its quality)."""

    from_gear: int
    to_gear: int
    kind: ShiftKind
    direction: Literal["up", "down"]
    power: Literal["on", "off"]
    skip: bool
    reason: str
    start_s: float
    phases: list[PhaseStart]
    torque_phase_s: float | None
    inertia_phase_s: float | None
    end_s: float | None
    duration_s: float | None
    completed: bool
    outcome: str  # an Outcome, or "under way"
    conversions: list[PowerTurn]


class ShiftQuality(TypedDict, total=False):
    """A shift's quality, measured in its window (metrics.shift_quality)."""

    peak_jerk_mps3: float
    vdv: float
    clutch1_energy_J: float
    clutch2_energy_J: float
    engine_flare_rpm: float
    engine_flare_ratio: float
    tie_up_Nm: float
    min_engine_speed_rpm: float
    max_engine_speed_rpm: float
    torque_phase_min_output_torque_ratio: float  # only where the shift has a torque phase


class ShiftMetrics(ShiftSummary, ShiftQuality):
    """A shift as metrics.json keeps it: the TCU's record and, where a sample lies in its window,
    its quality."""


# the phases of each shift type, in order
SEQUENCES: dict[ShiftKind, tuple[PhaseName, ...]] = {
    "power_on_upshift": ("torque_phase", "inertia_phase"),
    "power_off_downshift": ("torque_phase", "inertia_phase"),
    "power_on_downshift": ("inertia_phase", "handover"),
    "power_off_upshift": ("inertia_phase", "handover"),
}


@dataclass
class ShiftRecord:
    """Timing of one shift, filled in as it happens (its quality comes from the time series)."""

    from_gear: int
    to_gear: int
    start_s: float
    kind: ShiftKind
    phases: list[tuple[PhaseName, float]] = field(default_factory=list)   # (phase, start time)
    end_s: float | None = None
    outcome: Outcome | None = None      # completed, redirected (a new request took over), aborted
    reason: str = ""                    # what asked for it: schedule, kick-down, forced, rev limit, ...
    conversions: list[PowerTurn] = field(default_factory=list)  # power-on <-> power-off turns, with their times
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

    def summary(self) -> ShiftSummary:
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


@dataclass(frozen=True, slots=True)
class ShiftState:
    """What a shift phase knows of the shift it is part of (made by the controller at each phase's entry)."""

    record: ShiftRecord      # gears, type, start, whether it was turned round
    calibration: ShiftType   # the tables and times of its type
    off_going: Shaft          # the shaft of the gear it leaves ("odd" or "even")
    on_coming: Shaft          # the shaft of the gear it goes to
    inertia_last: bool       # the sequence ends with the inertia phase (the on-coming clutch carries it)


@dataclass(init=False, slots=True)
class ShiftCommands:
    """What a shift phase commands for the next step."""

    off_going: float                  # N.m, the off-going clutch's capacity
    on_coming: float                  # N.m, the on-coming clutch's capacity
    torque_max: float | None = None   # N.m, an engine torque limit it asks for (None: it asks none)
    torque_min: float | None = None   # N.m, an engine torque request (None: it asks none)
    result: str | None = None         # NEXT or DONE once its exit condition holds

    def __init__(self, off_going: float, on_coming: float, torque_max: float | None = None,
                 torque_min: float | None = None, result: str | None = None) -> None:
        # written out, not generated: mypyc compiles it (a dataclass's own __init__ runs interpreted)
        self.off_going = off_going
        self.on_coming = on_coming
        self.torque_max = torque_max
        self.torque_min = torque_min
        self.result = result
