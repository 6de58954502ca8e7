"""Shift-quality and run metrics from a run's time series."""

from __future__ import annotations

import math

import numpy as np

from dct_cosim.master import RunResult

RAD_S_TO_RPM = 30 / math.pi
JERK_FILTER_HZ = 10.0  # jerk is taken from the acceleration low-passed at this frequency


def _lowpass(signal: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Second-order critically damped low-pass, run forward and backward (zero phase)."""
    if len(signal) < 3:
        return signal.copy()
    alpha = dt / (dt + 1 / (2 * math.pi * cutoff_hz))

    def once(x: np.ndarray) -> np.ndarray:
        y = np.empty_like(x)
        y[0] = x[0]
        for k in range(1, len(x)):
            y[k] = y[k - 1] + alpha * (x[k] - y[k - 1])
        return y

    return once(once(signal)[::-1])[::-1]


def jerk(result: RunResult) -> np.ndarray:
    """Longitudinal jerk (m/s3) of the low-passed vehicle acceleration."""
    dt = result.scenario.step_s
    acceleration = _lowpass(result.signal("vehicle_acceleration"), dt, JERK_FILTER_HZ)
    return np.gradient(acceleration, dt) if len(acceleration) > 1 else np.zeros_like(acceleration)


def vibration_dose_value(acceleration: np.ndarray, dt: float) -> float:
    """VDV = (integral of a^4 dt)^(1/4), m/s^1.75, of the (unweighted) longitudinal acceleration."""
    return float(np.sum(acceleration**4) * dt) ** 0.25


def _change(result: RunResult, name: str) -> float:
    values = result.signal(name)
    return float(values[-1] - values[0])


def energy_account(result: RunResult) -> dict:
    """Engine work = losses + stored energy change, the clutch losses counted as heat (what the
    clutch parts hold now plus what went to ambient), and the heat account of the clutches."""
    engine_work = _change(result, "engine_work")
    mechanical = sum(_change(result, n) for n in ("sync_loss", "damper_loss", "road_loss", "brake_loss"))
    clutch_heat = _change(result, "clutch1_loss") + _change(result, "clutch2_loss")
    heat_stored, heat_to_ambient = _change(result, "heat_stored"), _change(result, "heat_to_ambient")
    dissipated = mechanical + heat_to_ambient
    stored = _change(result, "stored_energy") + heat_stored
    imbalance = engine_work - dissipated - stored
    throughput = max(abs(engine_work), dissipated, abs(stored), 1e-12)
    return {"engine_work": engine_work, "dissipated": dissipated, "stored_change": stored,
            "imbalance": imbalance, "imbalance_ratio": imbalance / throughput, "throughput": throughput,
            "heat": {"from_clutches": clutch_heat, "stored_change": heat_stored, "to_ambient": heat_to_ambient,
                     "imbalance": clutch_heat - heat_stored - heat_to_ambient}}


def compute_metrics(result: RunResult) -> dict:
    """The metrics.json content of a run."""
    scenario = result.scenario
    dt = scenario.step_s
    engine = result.signal("engine_speed")
    output_torque = result.signal("output_shaft_torque")
    acceleration = result.signal("vehicle_acceleration")
    speed = result.signal("vehicle_speed")
    shifts = result.shifts
    metrics = {
        "scenario": scenario.name,
        "status": result.status,
        "error": result.error,
        "simulated_s": float(result.time[-1]),
        "wall_s": result.wall_s,
        "shifts": shifts,
        "peak_jerk_mps3": float(np.max(np.abs(jerk(result)))) if len(engine) > 2 else float("nan"),
        "vdv": vibration_dose_value(acceleration, dt),
        "clutch1_energy_J": float(result.signal("clutch1_loss")[-1]),
        "clutch2_energy_J": float(result.signal("clutch2_loss")[-1]),
        "max_clutch1_temperature_C": float(np.max(result.signal("clutch1_temperature")) - 273.15),
        "max_clutch2_temperature_C": float(np.max(result.signal("clutch2_temperature")) - 273.15),
        "max_engine_speed_rpm": float(np.max(engine) * RAD_S_TO_RPM),
        "fuel_g": float(result.signal("fuel_mass")[-1] * 1e3),
        "engine_flare_rpm": max((s["engine_flare_rpm"] for s in shifts), default=0.0),
        "min_engine_speed_rpm": float(np.min(engine) * RAD_S_TO_RPM),
        "max_output_torque_Nm": float(np.max(output_torque)),
        "min_output_torque_Nm": float(np.min(output_torque)),
        "final_vehicle_speed_kmh": float(speed[-1] * 3.6),
        "gears_reached": sorted({1} | {s["to_gear"] for s in shifts if s["completed"]})
        if scenario.start_speed_kmh <= 0 else sorted({scenario.start_gear} | {s["to_gear"] for s in shifts
                                                                                 if s["completed"]}),
    }
    metrics["energy_J"] = energy_account(result)
    # said, not silent: what the vehicle file left to the Modelica model
    metrics["parameters_at_model_defaults"] = result.model_defaults
    if scenario.mode == "drive" and scenario.start_speed_kmh <= 0:
        metrics["lock_time_s"] = result.lock_time_s
    if scenario.mode == "creep":
        target = scenario.calibration.creep_speed_kmh
        settled = result.time >= min(0.5 * scenario.duration_s, result.time[-1])
        error = speed[settled] * 3.6 - target
        metrics["creep"] = {
            "target_kmh": target,
            "mean_speed_kmh": float(np.mean(speed[settled]) * 3.6),
            "max_abs_speed_error_kmh": float(np.max(np.abs(error))),
            "rms_speed_error_kmh": float(np.sqrt(np.mean(error**2))),
            "min_clutch1_slip_rad_s": float(np.min(np.abs(result.signal("clutch1_slip_speed")[settled]))),
        }
    return metrics
