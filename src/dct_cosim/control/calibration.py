"""TCU calibration data, as read from a calibration file (see scenarios/calibration/focus.toml).

Grouped as the TCU uses it: clutch limits, drive-off (standstill, hill hold, creep, launch),
synchronizers, one group per shift type, and the shift schedule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from dct_cosim.control.tables import Table1D, Table2D
from dct_cosim.copying import by_fields
from dct_cosim.gearbox import Shaft

# the four power types of a shift, each with its own [<kind>] table of the calibration
ShiftKind = Literal["power_on_upshift", "power_off_upshift", "power_on_downshift", "power_off_downshift"]
SHIFT_KINDS: tuple[ShiftKind, ...] = get_args(ShiftKind)

RPM = math.pi / 30  # rad/s per rpm
SHIFT_TIME_BUDGET_S = 1.1  # s: a shift's time budget where its calibration gives none


@dataclass
class ClutchLimits:
    """What every phase shares: actuator limit, clamp of a locked clutch, lock detection."""

    max_capacity: float      # N.m, actuator limit of each clutch
    clamp_margin: float      # locked clutch: capacity = margin * |engine torque| + offset
    clamp_offset: float      # N.m
    clamp_rate: float        # N.m/s, how fast a locked clutch's capacity follows its clamp
    lock_slip: float         # rad/s, |slip| below this counts as locked ...
    lock_hold_s: float       # ... once it has stayed there this long
    slip_detect: float       # rad/s, a clutch slipping this fast has broken away

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class DriveOff:
    """Standstill, hill hold, creep and launch."""

    launch_throttle: float         # pedal above this starts a launch
    launch_pid: dict               # PID on engine speed - designed engine speed (rad/s -> N.m)
    launch_max: float              # N.m, TCL1max of Eq. (35)
    launch_feed_forward: float     # share of the engine torque the clutch takes up front
    launch_rate: float             # N.m/s: the clutch torque rises no faster while launching
    launch_speed: Table1D          # designed engine speed (rad/s) against the pedal while slipping
    lockup_slip: float             # rad/s: below this slip the launch closes the clutch ...
    lockup_s: float                # ... along a smooth designed slip over this time
    anti_stall_speed: float        # rad/s: below this the clutch opens to save the engine
    creep_pid: dict                # PID on creep target - vehicle speed (m/s -> N.m)
    creep_max: float               # N.m
    creep_speed_kmh: float
    creep_ramp_s: float            # the creep target rises from 0 over this time
    brake_hold: float              # N.m of driver brake at standstill that opens the clutch
    standstill_kmh: float          # the car counts as stopped below this speed
    declutch_speed: float          # rad/s: in 1st or R below this engine speed, off the pedal, the clutch slips again
    hill_hold_grade: float         # hill hold on grades steeper than this (rise over run)
    hill_hold_s: float             # longest hold after the driver releases the brake
    hill_hold_release_s: float     # the held brake is released over this time
    vehicle_mass: float            # kg, the mass the TCU assumes (for the grade load)

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class Synchronizer:
    settle_s: float   # time for the sleeve to pass the dog teeth after synchronism
    slip: float       # rad/s, synchronizer slip that counts as engaged
    after_shift_s: float = 0.0  # no new preselection this soon after a shift (its lock-up settles)

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class ShiftType:
    """One shift type: power_on_upshift, power_off_upshift, power_on_downshift, power_off_downshift.

    A shift is a torque phase (handover of the load from the off-going to the on-coming clutch)
    and an inertia phase (the engine brought to the new gear's speed); the type fixes the order.
    """

    inertia_s: float                # designed duration of the inertia phase
    speed_pid: dict                 # PID on engine speed - designed speed (rad/s -> N.m)
    speed_margin: float             # the designed speed ends this fraction past the new gear's (the slip closes)
    off_going_torque: Table1D | None = None   # torque phase before the inertia phase: ratios of |engine torque|
    on_coming_torque: Table1D | None = None   # ... against the time in the phase
    torque_phase_timeout_s: float = 0.0
    handover_s: float = 0.0         # torque phase after the inertia phase: both clutches ramp over this time
    torque_reduction: float = 0.0   # engine torque cut in the inertia phase, a share of the torque at its start
    engine_assist: float = 0.0      # share of the inertia torque asked of the engine (rev matching)
    engine_assist_lead_s: float = 0.0   # ... asked this far ahead (the engine's air path lags)
    min_drive_share: float = 0.0    # power-on downshift: the off-going clutch keeps this share of the pedal torque

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class Schedule:
    """When to shift: speed thresholds against the pedal, with load adaption and protections."""

    throttle: list[float]
    upshift_kmh: dict[int, Table1D]     # shift up from gear N above these speeds
    downshift_kmh: dict[int, Table1D]   # shift down from gear N below these speeds
    min_gear_time_s: float
    kickdown_throttle: float            # pedal at or above this: kick-down, no minimum gear time
    kickdown_max_speed: float           # rad/s: a kick-down goes no lower than a gear that turns the engine faster
    pedal_settle_rate: float            # 1/s: no downshift begins while the pedal moves faster (it is still going)
    upshift_speed: float                # rad/s: upshift at this engine speed whatever the schedule
    max_downshift_speed: float          # rad/s: no downshift to a gear that would turn the engine faster
    over_speed: float                   # rad/s: off the pedal the wheels drive the engine past this: upshift, any mode
    min_drive_speed: float              # rad/s: downshift when the engine falls below this (gear > 1)
    reserve_acceleration: float         # m/s2: an upshift must leave at least this acceleration at the pedal
    preselect_hold_s: float             # a preselection stands at least this long
    preselect_max_speed: float          # rad/s: never spin the idle shaft faster than this
    preselect_acceleration: float       # m/s2: accelerating faster than this, preselect the next gear up
    kickdown_max_s: float = 1.0         # s: a kick-down goes no lower than a gear it would take longer to reach

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class Limits:
    """What no run may exceed (the run-time monitor, monitor.py, fails a run that does)."""

    facing_temperature: float = 823.15     # K: no clutch friction interface hotter
    engagement_energy_J: float = 150e3     # J of slip energy one engagement may put into a clutch
    tie_up_Nm: float = 20.0                # N.m the two clutches may carry against each other
    lug_speed: float = 650 * math.pi / 30  # rad/s: the engine never turns slower with a clutch locked ...
    lug_s: float = 0.1                     # ... for longer than this

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class Driveability:
    """The engine controller's driveability functions (engine.py): tip-in/tip-out shaping, anti-jerk."""

    jerk_target: float = 5.5        # m/s3: the torque request changes no faster than gives this at the wheels
    lag_s: float = 0.04             # s: time constant of the torque request's approach to the pedal
    anti_jerk_gain: float = 10.0    # N.m per rad/s of engine speed ahead of the wheels in gear
    anti_jerk_limit: float = 30.0   # N.m: the correction is bounded to this

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class ThermalEstimate:
    """The calibration of the TCU's clutch heat network and its thresholds ([clutch_protection])."""

    warning: float = 623.15            # K: the estimate warns, and the launch slips less, above this
    protect: float = 753.15            # K: above this the clutch no longer holds the car slipping
    energy_warning_J: float = 80e3     # J of slip energy in one engagement: warn, slip less ...
    energy_protect_J: float = 120e3    # ... and above this, as past the protection temperature
    rest_s: float = 5.0                # a protected clutch rests at least this long (and until below the warning)
    ambient: float = 293.15            # K
    facing_capacity: float = 40.0      # J/K, each friction facing's surface layer
    facing_conductance: float = 30.0   # W/K, from a facing into each of the two plates it touches
    plate_capacity: float = 1150.0     # J/K, each pressure plate
    centre_capacity: float = 2070.0    # J/K, the centre plate both clutches share
    housing_capacity: float = 7200.0   # J/K
    plate_to_housing: float = 2.0      # W/K at rest ...
    plate_to_housing_speed: float = 0.02   # ... plus this per rad/s of clutch speed
    housing_to_ambient: float = 10.0   # W/K at rest ...
    housing_to_ambient_speed: float = 1.0  # ... plus this per m/s of vehicle speed

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)


@dataclass
class Calibration:
    """All TCU calibration data (from the calibration file)."""

    # plant data the TCU knows (gear ratios, final drives, tire, engine-side inertia)
    gear_ratios: dict[int, float]
    final_drive: dict[int, float]
    tire_radius: float
    engine_inertia: float               # kg.m2, engine and clutch input side
    engine_full_load: Table1D           # N.m against rad/s: the most the engine can give (the ECU reports it)
    clutch: ClutchLimits
    drive_off: DriveOff
    sync: Synchronizer
    shifts: dict[ShiftKind, ShiftType]
    schedule: Schedule
    power_on_torque: float              # N.m: a shift is power-on above this engine torque
    shift_time_limit_s: float           # a shift not done this long after it began has failed
    torque_restore_rate: float          # N.m/s: an engine torque intervention is withdrawn this fast
    jerk_target: float                  # m/s3: inertia phases and handovers are stretched to stay below it
    shift_time_budget_s: float = SHIFT_TIME_BUDGET_S  # s: ... unless the shift would end later than this
    pedal_map: Table1D | None = None    # fraction of the way from drag to full load against the pedal (the ECU's)
    # each clutch's friction coefficient over the one its commands refer to, against the facing
    # temperature (K) and the slip speed (rad/s): the TCU scales its commands by it (None: no fade)
    friction_fade: dict[Shaft, Table2D] | None = None
    limits: Limits = field(default_factory=Limits)
    driveability: Driveability = field(default_factory=Driveability)
    protection: ThermalEstimate = field(default_factory=ThermalEstimate)
    top_gear: int = 6

    def overall_ratio(self, gear: int) -> float:
        """Engine-side speed over output-shaft speed in `gear` (negative in reverse)."""
        return self.gear_ratios[gear] * self.final_drive[gear]

    def __reduce__(self) -> tuple[Any, ...]:
        return by_fields(self)
