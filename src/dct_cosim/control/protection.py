"""Clutch protection as dry DCTs have it: the TCU's own estimate of each friction facing's
temperature (it has no temperature sensor and does not read the plant's), the protection level
the drive-off phases act on, and the compensation of each facing's friction fade.

A hot facing grips less (its friction fades), so a command at the reference friction
coefficient passes less torque than it asks. The TCU scales each command by the reference
coefficient over the facing's own at the estimated temperature and the slip now, from the
clutch's friction characteristic (`compensation`, `actuate`), as production TCUs scale their
torque-to-actuator conversion: what a clutch is asked is what it passes.

The estimate is a lumped heat network like the clutch's own (facing layers, pressure plates, the
shared centre plate, the housing, ambient), its data calibrated, its heat input the slip power
the TCU knows: the torque asked of a clutch, times an adapted friction factor (what the
compensation leaves unexplained), times the measured slip speed. Whenever one clutch alone slips
steadily, the torque it passes is the engine's (reported by the engine controller) less what
speeds up the engine's inertia, and the ratio of that torque to the one asked adapts the factor,
as production TCUs adapt it. Above the warning temperature the level rises from 0 to 1 at the
protection temperature (and likewise with the slip energy of the engagement under way, between
its warning and protection energies): the launch then slips at a lower engine speed (less slip
power, an earlier lock-up); past the protection temperature the clutch lets go of a car it would
hold slipping and the wheel brakes hold it, until the clutch has rested `rest_s` and its facing
has cooled below the warning temperature. Each change of state is kept with its time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dct_cosim.control.calibration import ThermalEstimate
from dct_cosim.control.tables import Table2D
from dct_cosim.gearbox import SHAFTS, Shaft

LOOKAHEAD_S = 0.1  # s: the level reads a facing where it will be this much later, about a clutch's letting go


@dataclass
class ClutchProtection:
    """Integrates the estimate at every TCU sample and says how hot each clutch is taken to be."""

    cal: ThermalEstimate
    step: float
    engine_inertia: float          # kg.m2 on the engine side of the clutches (calibration)
    facing: dict[Shaft, float] = field(default_factory=dict)
    plate: dict[Shaft, float] = field(default_factory=dict)
    centre: float = 0.0
    housing: float = 0.0
    protecting: dict[str, bool] = field(default_factory=lambda: {"odd": False, "even": False})
    events: list[dict] = field(default_factory=list)   # warnings and protections, with their times
    friction: dict[Shaft, float] = field(default_factory=lambda: {"odd": 1.0, "even": 1.0})  # adapted factors
    engine_speed: float | None = None
    engine_acceleration: float = 0.0
    engagement: dict[Shaft, float] = field(default_factory=lambda: {"odd": 0.0, "even": 0.0})  # J of slip so far
    warned: dict[str, bool] = field(default_factory=lambda: {"odd": False, "even": False})
    protected_since: dict[Shaft, float] = field(default_factory=lambda: {"odd": 0.0, "even": 0.0})
    fade: dict[Shaft, Table2D] | None = None  # each clutch's friction against its facing temperature and slip
    # what a command is scaled by so that the clutch passes the torque asked of it: the reference
    # friction coefficient over the facing's own at the estimated temperature and the slip
    compensation: dict[Shaft, float] = field(default_factory=lambda: {"odd": 1.0, "even": 1.0})
    heating: dict[Shaft, float] = field(default_factory=lambda: {"odd": 0.0, "even": 0.0})  # K/s, each facing now

    TASK_S = 0.01  # s: the estimate runs as a 10 ms task, as a TCU's thermal model does

    def __post_init__(self) -> None:
        ambient = self.cal.ambient
        self.facing = {"odd": ambient, "even": ambient}
        self.plate = {"odd": ambient, "even": ambient}
        self.centre = self.housing = ambient
        self.every = max(int(round(self.TASK_S / self.step)), 1)
        self.countdown = 1

    def update(self, t: float, m, capacity: dict[Shaft, float]) -> None:
        """Called at every TCU sample with the torques asked of the clutches over the step just
        made; every TASK_S one explicit step of the network under their slip power (its time
        constants are a second and more), and the compensation of each clutch's fade."""
        self.countdown -= 1
        if self.countdown > 0:
            return
        self.countdown = self.every
        cal, dt = self.cal, self.every * self.step
        slips: dict[Shaft, float] = {"odd": m.clutch1_slip_speed, "even": m.clutch2_slip_speed}
        self._adapt(m, capacity, slips)
        g_plate = cal.plate_to_housing + cal.plate_to_housing_speed * abs(m.clutch_input_speed)
        into_centre = 0.0
        into_housing = g_plate * (self.centre - self.housing)
        for shaft in SHAFTS:
            power = self.friction[shaft] * capacity[shaft] * abs(slips[shaft])
            # an engagement lasts while the clutch slips under a command; locked or open it is over
            slipping = capacity[shaft] > 0.0 and abs(slips[shaft]) > self.ADAPT_MIN_SLIP
            self.engagement[shaft] = self.engagement[shaft] + power * dt if slipping else 0.0
            to_plate = cal.facing_conductance * (self.facing[shaft] - self.plate[shaft])
            to_centre = cal.facing_conductance * (self.facing[shaft] - self.centre)
            plate_out = g_plate * (self.plate[shaft] - self.housing)
            self.heating[shaft] = (power - to_plate - to_centre) / cal.facing_capacity
            self.facing[shaft] += dt * self.heating[shaft]
            self.plate[shaft] += dt * (to_plate - plate_out) / cal.plate_capacity
            into_centre += to_centre
            into_housing += plate_out
        self.centre += dt * (into_centre - g_plate * (self.centre - self.housing)) / cal.centre_capacity
        to_ambient = (cal.housing_to_ambient + cal.housing_to_ambient_speed * abs(m.vehicle_speed)) \
            * (self.housing - cal.ambient)
        self.housing += dt * (into_housing - to_ambient) / cal.housing_capacity
        for shaft in SHAFTS:
            self._states(t, shaft)
            if self.fade is not None:
                self.compensation[shaft] = 1.0 / self.fade[shaft](self.facing[shaft], abs(slips[shaft]))

    ADAPT_FILTER_S = 0.05  # s: the engine's acceleration and the friction factor are low-passed
    ADAPT_MIN_NM = 10.0  # N.m: a command this small says too little about the friction
    ADAPT_MIN_SLIP = 5.0  # rad/s: nor does a clutch that hardly slips
    ADAPT_MAX_INERTIA = 0.1  # ... nor one whose engine's inertia torque is more than this share of the command

    def _adapt(self, m, capacity: dict[Shaft, float], slips: dict[Shaft, float]) -> None:
        dt = self.every * self.step
        alpha = dt / (self.ADAPT_FILTER_S + dt)
        if self.engine_speed is None:  # (no acceleration known before a second sample)
            self.engine_speed = m.engine_speed
            return
        now = (m.engine_speed - self.engine_speed) / dt
        self.engine_acceleration += alpha * (now - self.engine_acceleration)
        self.engine_speed = m.engine_speed
        slipping = [shaft for shaft in SHAFTS
                    if capacity[shaft] > self.ADAPT_MIN_NM and abs(slips[shaft]) > self.ADAPT_MIN_SLIP]
        others_open = all(capacity[s] <= 0.0 for s in SHAFTS if s not in slipping)
        # the filtered acceleration lags a fast one: only a steady slip (a launch held at its engine
        # speed, a hold on the clutch), the engine's inertia torque small now and filtered, says
        # what the clutch passes
        inertia = self.engine_inertia * max(abs(now), abs(self.engine_acceleration))
        steady = len(slipping) == 1 and inertia <= self.ADAPT_MAX_INERTIA * capacity[slipping[0]]
        if steady and others_open:
            shaft = slipping[0]
            passed = (m.engine_torque - self.engine_inertia * self.engine_acceleration) * (1.0 if slips[shaft] > 0
                                                                                          else -1.0)
            measured = min(max(passed / capacity[shaft], 0.5), 1.5)
            self.friction[shaft] += alpha * (measured - self.friction[shaft])

    def _states(self, t: float, shaft: Shaft) -> None:
        level = self.level(shaft)
        if not self.warned[shaft] and level > 0.0:
            self.warned[shaft] = True
            self._event(t, shaft, "warning")
        if not self.protecting[shaft] and level >= 1.0:
            self.protecting[shaft] = True
            self.protected_since[shaft] = t
            self._event(t, shaft, "protection")
        elif self.protecting[shaft] and level <= 0.0 and t - self.protected_since[shaft] >= self.cal.rest_s:
            self.protecting[shaft] = False
            self._event(t, shaft, "cooled")
        if self.warned[shaft] and level <= 0.0 and not self.protecting[shaft]:
            self.warned[shaft] = False

    def _event(self, t: float, shaft: Shaft, kind: str) -> None:
        self.events.append({"time_s": t, "clutch": "clutch1" if shaft == "odd" else "clutch2", "event": kind,
                            "estimate_C": round(self.facing[shaft] - 273.15, 1),
                            "engagement_kJ": round(self.engagement[shaft] / 1e3, 1)})

    def actuate(self, capacity: dict[Shaft, float], limit: float) -> tuple[float, float]:
        """The commands to clutch 1's and clutch 2's actuators: the torque the TCU wants of each
        (`capacity`) at the reference friction coefficient, its fade compensated. A faded clutch
        carries no more than the actuator's `limit` gives, and `capacity` is held to that (the
        phases ramp from what the clutch can carry)."""
        compensation = self.compensation
        for shaft in SHAFTS:
            capacity[shaft] = min(capacity[shaft], limit / compensation[shaft])
        return capacity["odd"] * compensation["odd"], capacity["even"] * compensation["even"]

    def level(self, shaft: Shaft) -> float:
        """0 below the warning temperature and energy, rising to 1 at the protection ones: the
        temperature where the facing will be `LOOKAHEAD_S` on at the rate it heats now (a facing
        that flashes up at a full-load launch's slip power goes on heating while its clutch lets go)."""
        cal = self.cal
        ahead = self.facing[shaft] + max(self.heating[shaft], 0.0) * LOOKAHEAD_S
        heat = (ahead - cal.warning) / (cal.protect - cal.warning)
        energy = (self.engagement[shaft] - cal.energy_warning_J) / (cal.energy_protect_J - cal.energy_warning_J)
        return min(max(heat, energy, 0.0), 1.0)
