"""The paper's phase-based equations of motion as a plant with the FMU plant's step interface.

Liu et al. (2009) write one set of equations per operating phase: launch (1)-(5), upshift
torque phase (10)-(13) and inertia phase (14)-(17), downshift inertia phase (18)-(21) and
torque phase (22)-(34). Each set follows from the status of the two clutches:

- a slipping clutch transmits its capacity P*C*mu (here the commanded capacity) in the
  direction of its slip, Eq. (9) second line;
- an engaged clutch joins the clutch input side I1 to its shaft; its torque is whatever
  keeps it engaged, Eq. (9) first line, TCL = Tin - I1*dw1 (minus the other clutch);
- a clutch turns from engaged to slipping when that torque exceeds its capacity, and from
  slipping to engaged when its slip speed reaches zero (the paper's phase-end conditions).

With the synchronizers as switches (a shaft in gear turns at w6 * i_gear * ia), the speeds
left independent are we, w1 (unless a clutch is engaged), w6 and ww, and the equations
below reduce to the paper's set for each phase, e.g. both clutches slipping in the 1-2 shift:
Eq. (14) Te - TCL1 - TCL2 = Ie dwe + I1 dw1, Eq. (15) TCL1 i1 + TCL2 i2 = (I2 i2^2 + I3 i1^2
+ I4) ia1 dw6 + To/ia1 + I6 dw6/ia1 (here multiplied through by ia1), Eqs. (16), (17).

Differences from the Modelica plant, by design: clutches follow the ideal engaged/slipping
switch of Eq. (9) (no bristle compliance, no stiction beyond the capacity); synchronizers,
which the paper leaves out, brake a newly selected gear with their cone capacity like a
slipping clutch and then become rigid switches (no dog-teeth compliance); the transfer
shaft and gear inertias are lumped as in Eqs. (15) and (32). The engine map,
idle governor and road load use the same data (the vehicle file) but are written here again;
so is the TCU's engine torque intervention (a limit with the spark retard's lag, a request with
the air path's), which the paper's combined engine and clutch control implies, and the lags of
the manifold's filling and of the induction, between the throttle and the torque. Wheel brakes,
the rev limiter, fuel and clutch heat are not in the paper and not here.
It is integrated with classical fourth-order Runge-Kutta at a fixed sub-step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from dct_cosim.contract import INPUTS, OUTPUTS, Contract, read_contract
from dct_cosim.gearbox import SIX_SPEED, sync_name
from dct_cosim.internals import (
    CHARGES,
    CLUTCH_AMBIENT_TEMPERATURE,
    CLUTCH_INPUT_SPEED,
    ENGINE_SPEED,
    ENGINE_START_TEMPERATURE,
    HALF_SHAFT_TWIST,
    INPUT_SHAFT_TWIST,
    OUTPUT_SHAFT_SPEED,
    SHAFT_SPEED,
    VEHICLE_SPEED,
    output_side_inertia,
    overall_ratios,
    wheel_side_inertia,
)
from dct_cosim.plants.build import build_fmu
from dct_cosim.plants.plant import PlantError
from dct_cosim.plants.reference.engine import PaperEngine
from dct_cosim.road import road_load

SLIPPING, ENGAGED = 0, 1
STICK_BAND = 0.05  # rad/s: a slip this small counts as closed
ODD, EVEN = 0, 1

# state vector layout
(TWIST_IN, W_E, W_1, W_ODD, W_EVEN, W_6, TWIST_OUT, W_W,
 E_ENGINE, E_CL1, E_CL2, E_DAMPER, E_ROAD, HEIGHT, E_SYNC, TAU_BOOST, TAU_REDUCTION,
 CHARGE_MANIFOLD, CHARGE_CYLINDER) = range(19)
N_STATES = 19

NO_TORQUE_LIMIT = 1000.0  # N.m: the intervention inputs at these values do nothing


@dataclass
class _Variable:
    name: str
    unit: str
    causality: str = "output"
    start: float | None = None


@lru_cache(maxsize=1)
def _driveline_contract() -> Contract:
    return read_contract(build_fmu())


class ReferencePlant:
    """Same interface as FmuPlant (start, step, read, close, variables, time)."""

    def __init__(self, vehicle_parameters: Mapping[str, float], substeps: int = 4,
                 contract: Contract | None = None) -> None:
        self.substeps = substeps
        self.inputs = list(INPUTS)
        self.outputs = list(OUTPUTS)
        # it offers the Driveline's contract (`contract`, default the one of the Driveline FMU built
        # here): its units, and the parameter values it starts from, are the ones the Driveline declares
        contract = contract or _driveline_contract()
        self.variables = {name: _Variable(name, contract.unit(name), contract.ports[name].causality)
                          for name in OUTPUTS + INPUTS}
        self.variables.update({name: _Variable(name, "", "parameter", value)
                               for name, value in contract.parameters.items()})
        self.base = {**contract.parameters, **vehicle_parameters}  # what the vehicle leaves out: the model's
        self.messages: list[str] = []
        self.time = 0.0
        self.x = np.zeros(N_STATES)
        self.gear: list[int | None] = [None, None]   # the gear selected on each shaft (odd, even)
        self.in_gear: list[bool] = [False, False]    # ... and synchronized
        self.status: list[int] = [SLIPPING, SLIPPING]  # each clutch
        self.sync_loss_jumps = 0.0
        self.last_u: list[float] = []

    # -- data --------------------------------------------------------------------------
    def _configure(self, parameters: Mapping[str, float]) -> None:
        p = {**self.base, **parameters}
        self.Ie, self.I1, self.I2, self.I3 = p["Ie"], p["I1"], p["I2"], p["I3"]
        self.I4, self.I5, self.I6 = p["I4"], p["I5"], p["I6"]
        self.ki, self.ci, self.ko, self.co = p["ki"], p["ci"], p["ko"], p["co"]
        for name, value in (("Ie", self.Ie), ("I1", self.I1), ("I6", self.I6)):
            if not value > 0:
                raise PlantError(f"reference plant: parameter '{name}' = {value} must be positive")
        if p["engine.P_accessory"] != 0:  # the paper's engine drives no accessories: refuse, not ignore
            raise PlantError(f"reference plant: engine.P_accessory = {p['engine.P_accessory']} W: the paper's model "
                             "has no accessory load (run the FMU plant)")
        self.t_engine = p[ENGINE_START_TEMPERATURE]
        if self.t_engine < max(p["engine.T_friction_reference"], p["engine.T_enrichment_end"]):
            raise PlantError(f"reference plant: {ENGINE_START_TEMPERATURE} = {self.t_engine:g} K: the paper's engine "
                             "is warm, its model has no cold start (run the FMU plant)")
        if "i7" in p:  # a seven-speed vehicle's data: the paper's gearbox has six speeds
            raise PlantError("reference plant: a seventh gear (i7): the paper's model is the six-speed DCT of its "
                             "Fig. 2 (run the FMU plant, DCT.Driveline7)")
        ia1, ia2 = p["ia1"], p["ia2"]
        # overall ratio (engine side over output shaft) of each gear, Table 1
        self.ratio = overall_ratios(p, SIX_SPEED)
        self.ia1, self.ia2 = ia1, ia2
        self.mass = p["vehicle.m"] + p["vehicle.m_extra"]
        self.r = p["vehicle.r_tire"]
        self.I_vehicle = wheel_side_inertia(p)
        self.f_roll, self.c_d, self.area = p["vehicle.f_roll"], p["vehicle.c_d"], p["vehicle.area"]
        self.rho, self.g = p["vehicle.rho_air"], p["vehicle.g_n"]
        self.v_roll, self.f_speed = p["vehicle.v_roll"], p["vehicle.f_speed"]
        self.engine = PaperEngine(p)
        self.t_ambient = p[CLUTCH_AMBIENT_TEMPERATURE]
        self.mu_ref = p["clutch1.mu_ref"]
        self.cone = {g: p[f"{sync_name(g)}.tau_cone"] for g in SIX_SPEED.gears}
        self.gear_ratio = {g: -p["iR"] if g == -1 else p[f"i{g}"] for g in SIX_SPEED.gears}
        self.J_out = output_side_inertia(p)

    def road_load(self, v: float, grade: float) -> tuple[float, float]:
        """Eq. (8): TLoad = (f W + RA + RG) r; returns (torque, dissipated power)."""
        return road_load(self.mass, self.f_roll, self.c_d * self.area, self.rho, self.v_roll, self.r, v, grade, self.g,
                         self.f_speed)

    # -- equations of motion -----------------------------------------------------------------
    def _shaft_inertia(self, shaft: int) -> float:
        return self.I3 if shaft == ODD else self.I2

    def _derivatives(self, x: np.ndarray, u: Sequence[float]) -> tuple[np.ndarray, dict]:
        throttle, cap1, cap2, _, _, grade = u[:6]
        cap = (max(cap1, 0.0), max(cap2, 0.0))
        we, w1, w6, ww = x[W_E], x[W_1], x[W_6], x[W_W]
        shaft_speed = (x[W_ODD], x[W_EVEN])
        # torque intervention as the Modelica engine has it: a reduction with the spark
        # retard's time constant, a request above the pedal with the air path's
        demand, full, closed = self.engine.torques(we, throttle, x[CHARGE_CYLINDER])
        torque_max, torque_min = u[7], u[8]
        boost, reduction = x[TAU_BOOST], x[TAU_REDUCTION]
        te = max(min(demand + boost, full) - reduction, closed)
        t_in = self.ki * x[TWIST_IN] + self.ci * (we - w1)          # Eq. (6)
        t_out = self.ko * x[TWIST_OUT] + self.co * (w6 - ww)        # Eq. (7)
        t_load, road_power = self.road_load(ww * self.r, grade)     # Eq. (8)
        # overall ratio of the shafts turning rigidly with w6 (gear selected and synchronized)
        ratio = [self.ratio[g] if g is not None and self.in_gear[s] else None for s, g in enumerate(self.gear)]
        # a selected gear not yet synchronous: its cone brakes the shaft (torque at the transfer shaft)
        t_sync = [0.0, 0.0]
        for s in (ODD, EVEN):
            g = self.gear[s]
            if g is not None and not self.in_gear[s]:
                slip = shaft_speed[s] / self.gear_ratio[g] - self._final_drive(g) * w6
                t_sync[s] = self.cone[g] * (1.0 if slip > 0 else -1.0 if slip < 0 else 0.0)

        # output-side inertia: every shaft in gear turns rigidly with w6
        j6 = self.J_out + sum(self._shaft_inertia(s) * r ** 2 for s, r in enumerate(ratio) if r is not None)
        engaged = [s for s in (ODD, EVEN) if self.status[s] == ENGAGED]
        t_cl = [0.0, 0.0]
        for s in (ODD, EVEN):
            if self.status[s] == SLIPPING:
                slip = w1 - shaft_speed[s]
                t_cl[s] = cap[s] * (1.0 if slip > 0 else -1.0 if slip < 0 else 0.0)   # Eq. (9), slipping
        dx = np.zeros(N_STATES)
        dx[TWIST_IN] = we - w1
        dx[W_E] = (te - t_in) / self.Ie                               # Eqs. (1), (10), (14), (18), (22)
        if not engaged:
            dw1 = (t_in - t_cl[ODD] - t_cl[EVEN]) / self.I1           # Eqs. (2), (23)
            drive = sum(t_cl[s] * r for s, r in enumerate(ratio) if r is not None)
            drive += sum(t_sync[s] * self._final_drive(self.gear[s]) for s in (ODD, EVEN) if t_sync[s])
            dw6 = (drive - t_out) / j6                                # Eqs. (15), (32)
        else:
            k = engaged[0]
            other = EVEN if k == ODD else ODD
            # engaged clutch k: w1 = r_k w6, so I1 joins the output side; Eqs. (3)-(4), (11)-(12), (19)-(20)
            r_k = ratio[k]
            if r_k is None:  # pragma: no cover - a clutch engages only with its gear in
                raise PlantError("reference plant: an engaged clutch without its gear in")
            other_ratio = ratio[other]
            other_drive = t_cl[other] * (other_ratio if other_ratio is not None else 0.0)
            other_drive += t_sync[other] * self._final_drive(self.gear[other]) if t_sync[other] else 0.0
            dw6 = ((t_in - t_cl[other]) * r_k + other_drive - t_out) / (j6 + self.I1 * r_k**2)
            dw1 = r_k * dw6
            t_cl[k] = t_in - t_cl[other] - self.I1 * dw1              # Eq. (9), engaged
        dx[W_1] = dw1
        dx[W_6] = dw6
        for s in (ODD, EVEN):
            if ratio[s] is not None:
                dx[W_ODD + s] = ratio[s] * dw6
            else:  # free shaft: its clutch and, while synchronizing, the cone through the gear
                g = self.gear[s]
                cone = t_sync[s] / self.gear_ratio[g] if g is not None else 0.0
                dx[W_ODD + s] = (t_cl[s] - cone) / self._shaft_inertia(s)
        engine = self.engine
        dx[TAU_BOOST] = (max(torque_min - demand, 0.0) - boost) / engine.t_air
        w_filling = max(we, engine.w_filling_min)
        dx[CHARGE_MANIFOLD] = (engine.pedal_fraction(we, throttle) - x[CHARGE_MANIFOLD]) * w_filling / engine.filling
        dx[CHARGE_CYLINDER] = (x[CHARGE_MANIFOLD] - x[CHARGE_CYLINDER]) * w_filling / engine.phi_induction
        dx[TAU_REDUCTION] = (max(demand + boost - torque_max, 0.0) - reduction) / engine.t_spark
        dx[TWIST_OUT] = w6 - ww
        dx[W_W] = (t_out - t_load) / self.I_vehicle                  # Eqs. (5), (13), (17), (21), (28)
        dx[E_ENGINE] = te * we
        dx[E_CL1] = t_cl[ODD] * (w1 - shaft_speed[ODD])
        dx[E_CL2] = t_cl[EVEN] * (w1 - shaft_speed[EVEN])
        dx[E_DAMPER] = self.ci * (we - w1) ** 2 + self.co * (w6 - ww) ** 2
        dx[E_ROAD] = road_power
        dx[HEIGHT] = ww * self.r * grade / math.sqrt(1.0 + grade * grade)
        sync_slip = self._sync_slips(x)
        dx[E_SYNC] = sum(t_sync[s] * sync_slip[s] for s in (ODD, EVEN))
        return dx, {"sync_slip": sync_slip, "te": te, "demand": demand, "t_in": t_in, "t_out": t_out, "t_cl": t_cl,
                    "cap": cap, "accel": dx[W_W] * self.r}

    # -- phase switching -------------------------------------------------------------------------
    def _sync_slips(self, x: np.ndarray) -> list[float]:
        """Slip of the synchronizer selected on each shaft (gear side minus transfer shaft)."""
        return [x[W_ODD + s] / self.gear_ratio[g] - self._final_drive(g) * x[W_6] if g is not None else 0.0
                for s, g in enumerate(self.gear)]

    def _final_drive(self, gear: int | None) -> float:
        return self.ia2 if gear in (3, 4) else self.ia1

    def _output_inertia(self, skip: int | None = None) -> float:
        """I6, transfer shafts, and every input shaft in gear, reflected to the output shaft."""
        return self.J_out + sum(self._shaft_inertia(o) * self.ratio[g] ** 2 for o, g in enumerate(self.gear)
                                if o != skip and g is not None and self.in_gear[o])

    def _select_gears(self, u: Sequence[float]) -> None:
        """A newly selected gear starts synchronizing; a deselected one leaves its shaft free."""
        for s, value in ((ODD, u[3]), (EVEN, u[4])):
            number = int(round(value))
            gear = number if number in self.ratio and (number in (1, 3, 5, -1)) == (s == ODD) else None
            if gear == self.gear[s]:
                continue
            self.gear[s] = gear
            self.in_gear[s] = False
            self.status[s] = SLIPPING
            self._check_synchronized(s, None)

    def _check_synchronized(self, s: int, previous_slip: float | None) -> None:
        """The synchronizer locks when its slip reaches zero: the shaft joins w6, momentum kept."""
        gear = self.gear[s]
        if gear is None or self.in_gear[s]:
            return
        x = self.x
        r = self.ratio[gear]
        slip = x[W_ODD + s] / self.gear_ratio[gear] - self._final_drive(gear) * x[W_6]
        if abs(slip) > 1e-9 and (previous_slip is None or slip * previous_slip > 0.0):
            return
        before = self.kinetic_energy()
        j_rest = self._output_inertia(skip=s)
        j_shaft = self._shaft_inertia(s)
        w6 = (j_rest * x[W_6] + j_shaft * r * x[W_ODD + s]) / (j_rest + j_shaft * r * r)
        self.in_gear[s] = True
        self.x = self._merged(w6, None)
        self.sync_loss_jumps += before - self.kinetic_energy()

    def _release_overloaded(self, u: Sequence[float]) -> None:
        """An engaged clutch breaks away when holding it takes more than its capacity."""
        _, extra = self._derivatives(self.x, u)
        for s in (ODD, EVEN):
            if self.status[s] == ENGAGED and (abs(extra["t_cl"][s]) > extra["cap"][s] * (1.0 + 1e-9)
                                              or self.gear[s] is None):
                self.status[s] = SLIPPING

    def _engage_where_slip_crossed_zero(self, u: Sequence[float], previous_slip: list[float]) -> None:
        """A slipping clutch whose slip reached zero engages if its capacity can hold it. "Reached"
        includes hovering within STICK_BAND of zero: the sign switch of Eq. (9) inside a Runge-Kutta
        step can hold a slip that closes against a matched torque just off zero without crossing."""
        x = self.x
        cap = (max(u[1], 0.0), max(u[2], 0.0))
        for s in (ODD, EVEN):
            slip = x[W_1] - x[W_ODD + s]
            gear = self.gear[s]
            if (self.status[s] == SLIPPING and cap[s] > 0.0 and gear is not None and self.in_gear[s]
                    and (abs(slip) < STICK_BAND or slip * previous_slip[s] < 0.0) and ENGAGED not in self.status):
                # join I1 to the shaft, momentum kept
                r = self.ratio[gear]
                j6 = self._output_inertia()
                w6 = (j6 * x[W_6] + self.I1 * r * x[W_1]) / (j6 + self.I1 * r * r)
                self.status[s] = ENGAGED
                _, trial = self._derivatives(self._merged(w6, r), u)
                if abs(trial["t_cl"][s]) <= cap[s]:
                    self.x = self._merged(w6, r)
                else:
                    self.status[s] = SLIPPING

    def _merged(self, w6: float, r: float | None) -> np.ndarray:
        """State with w6 set and everything rigid with it moved along (r: ratio of a clutch engaging)."""
        x = self.x.copy()
        x[W_6] = w6
        for o, gear in enumerate(self.gear):
            if gear is not None and self.in_gear[o]:
                x[W_ODD + o] = self.ratio[gear] * w6
        if r is not None:
            x[W_1] = r * w6
        elif ENGAGED in self.status:
            x[W_1] = x[W_ODD + self.status.index(ENGAGED)]
        return x

    def kinetic_energy(self) -> float:
        x = self.x
        return 0.5 * (self.Ie * x[W_E] ** 2 + self.I1 * x[W_1] ** 2 + self.I3 * x[W_ODD] ** 2
                      + self.I2 * x[W_EVEN] ** 2 + self.J_out * x[W_6] ** 2 + self.I_vehicle * x[W_W] ** 2)

    # -- plant interface ---------------------------------------------------------------------------
    def start(self, parameters: Mapping[str, float] | None = None, start_time: float = 0.0,
              start_inputs: Mapping[str, float] | None = None,
              start_states: Mapping[str, float] | None = None) -> np.ndarray:
        """Initial conditions of the paper (t = 0, we = idle, all else at rest) or a moving start."""
        self._configure(parameters or {})
        self.time = start_time
        self.x = np.zeros(N_STATES)
        self.x[W_E] = self.engine.w_idle
        self.x[W_1] = self.engine.w_idle  # the clutch input side turns with the engine through its damper
        states = dict(start_states or {})
        names = {ENGINE_SPEED: W_E, CLUTCH_INPUT_SPEED: W_1, SHAFT_SPEED["odd"]: W_ODD, SHAFT_SPEED["even"]: W_EVEN,
                 OUTPUT_SHAFT_SPEED: W_6, VEHICLE_SPEED: W_W, INPUT_SHAFT_TWIST: TWIST_IN,
                 HALF_SHAFT_TWIST: TWIST_OUT, CHARGES[0]: CHARGE_MANIFOLD, CHARGES[1]: CHARGE_CYLINDER}
        for name, value in states.items():
            if name in names:
                self.x[names[name]] = value
        self.gear = [None, None]
        self.in_gear = [False, False]
        self.status = [SLIPPING, SLIPPING]
        self.sync_loss_jumps = 0.0
        given = dict(start_inputs or {})
        u = [given.get("throttle", 0.0), given.get("clutch1_capacity", 0.0), given.get("clutch2_capacity", 0.0),
             given.get("gear_odd", 1.0), given.get("gear_even", 0.0), given.get("grade", 0.0),
             0.0, NO_TORQUE_LIMIT, -NO_TORQUE_LIMIT]
        self._select_gears(u)
        self.sync_loss_jumps = 0.0
        # a moving start in gear: the clutch of that shaft is engaged
        for s in (ODD, EVEN):
            if self.gear[s] is not None and abs(self.x[W_1] - self.x[W_ODD + s]) < 1e-9 and self.x[W_6] > 0:
                self.status[s] = ENGAGED
        self.last_u = u
        return self.read()

    def step(self, inputs: Sequence[float], step_size: float) -> np.ndarray:
        u = list(inputs)
        if not all(math.isfinite(v) for v in u):
            raise PlantError(f"reference plant: non-finite input at t={self.time:.6f} s")
        if u[6] > 0.0:
            raise PlantError(f"reference plant: wheel brakes are not in the paper's model (t={self.time:.3f} s); "
                             "use the FMU plant")
        self._select_gears(u)
        h = step_size / self.substeps
        for _ in range(self.substeps):
            slip_before = [self.x[W_1] - self.x[W_ODD], self.x[W_1] - self.x[W_EVEN]]
            sync_before = self._sync_slips(self.x)
            self._release_overloaded(u)
            x = self.x
            k1, _ = self._derivatives(x, u)
            k2, _ = self._derivatives(x + 0.5 * h * k1, u)
            k3, _ = self._derivatives(x + 0.5 * h * k2, u)
            k4, _ = self._derivatives(x + h * k3, u)
            self.x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            self._release_overloaded(u)
            self._engage_where_slip_crossed_zero(u, slip_before)
            for s in (ODD, EVEN):
                self._check_synchronized(s, sync_before[s])
            if not np.all(np.isfinite(self.x)):
                raise PlantError(f"reference plant: non-finite state at t={self.time:.6f} s")
        self.time += step_size
        self.last_u = u
        return self.read()

    def read(self) -> np.ndarray:
        x = self.x
        dx, extra = self._derivatives(x, self.last_u)
        t_cl = extra["t_cl"]
        stored = (self.kinetic_energy() + 0.5 * self.ki * x[TWIST_IN] ** 2 + 0.5 * self.ko * x[TWIST_OUT] ** 2
                  + self.mass * self.g * x[HEIGHT])
        values = {
            "engine_torque_demand": extra["demand"],
            "engine_speed": x[W_E], "engine_torque": extra["te"], "clutch_input_speed": x[W_1],
            "solid_shaft_speed": x[W_ODD], "hollow_shaft_speed": x[W_EVEN], "transfer1_speed": self.ia1 * x[W_6],
            "transfer2_speed": self.ia2 * x[W_6], "output_shaft_speed": x[W_6], "wheel_speed": x[W_W],
            "vehicle_speed": x[W_W] * self.r, "vehicle_acceleration": extra["accel"],
            "input_shaft_torque": extra["t_in"], "output_shaft_torque": extra["t_out"],
            "clutch1_torque": t_cl[ODD], "clutch2_torque": t_cl[EVEN],
            "clutch1_slip_speed": x[W_1] - x[W_ODD], "clutch2_slip_speed": x[W_1] - x[W_EVEN],
            "sync_odd_slip_speed": extra["sync_slip"][ODD], "sync_even_slip_speed": extra["sync_slip"][EVEN],
            "engine_work": x[E_ENGINE], "clutch1_loss": x[E_CL1], "clutch2_loss": x[E_CL2],
            "sync_loss": x[E_SYNC] + self.sync_loss_jumps, "damper_loss": x[E_DAMPER], "road_loss": x[E_ROAD],
            "stored_energy": stored,
            # the paper's gearbox is lossless
            "gearbox_loss": 0.0,
            # not in the paper's model: no brakes, no fuel, and the clutch heat stays in an ideal sink
            "brake_loss": 0.0, "heat_stored": x[E_CL1] + x[E_CL2], "heat_to_ambient": 0.0,
            "clutch1_temperature": self.t_ambient, "clutch2_temperature": self.t_ambient,
            "centre_plate_temperature": self.t_ambient, "housing_temperature": self.t_ambient,
            "clutch1_friction_coefficient": self.mu_ref, "clutch2_friction_coefficient": self.mu_ref,
            "engine_stalled": 0.0, "engine_fuel_cut": 0.0, "fuel_flow": 0.0, "fuel_mass": 0.0,
            "wheel_brake_torque": 0.0,
            # nor an engine's warm-up: it runs warm at its start temperature
            "engine_coolant_temperature": self.t_engine, "engine_oil_temperature": self.t_engine,
        }
        return np.array([values[name] for name in OUTPUTS])

    def close(self) -> None:
        pass

    def __enter__(self) -> ReferencePlant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
