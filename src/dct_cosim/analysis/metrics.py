"""Shift-quality and run metrics from a run's time series."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import cast

import numpy as np

from dct_cosim.analysis.cycle_metrics import against_measured, cycle_metrics
from dct_cosim.analysis.driveability import run_driveability
from dct_cosim.analysis.filters import JERK_FILTER_HZ, lowpass_parts, parts, vibration_dose_value
from dct_cosim.analysis.performance import acceleration_metrics, floored_span
from dct_cosim.analysis.rating import NO_RATING, RatingModel
from dct_cosim.analysis.series import change, extremes, running_sum, value_at
from dct_cosim.control.shift_record import ShiftMetrics, ShiftQuality, ShiftSummary
from dct_cosim.cosim.result import RunResult
from dct_cosim.gearbox import shaft_of

RAD_S_TO_RPM = 30 / math.pi
def jerk_parts(result: RunResult) -> Iterator[tuple[int, np.ndarray]]:
    """Longitudinal jerk (m/s3) of the low-passed vehicle acceleration, part by part: (first
    sample, jerk of its part). Each part's gradient is numpy's of the whole signal at those samples
    (read with a neighbour either side), so memory holds one part, whatever the run's length."""
    count, dt = len(result.times), result.sample_s
    if count < 3:
        acceleration = result.signal_part("vehicle_acceleration", 0, count)
        yield 0, np.gradient(acceleration, dt) if count > 1 else np.zeros(count)
        return
    smooth = lowpass_parts(lambda start, stop: result.signal_part("vehicle_acceleration", start, stop),
                            count, dt, JERK_FILTER_HZ)
    for start, stop in parts(0, count):
        low, high = max(start - 1, 0), min(stop + 1, count)
        yield start, np.gradient(smooth.read(low, high), dt)[start - low:start - low + stop - start]
    smooth.close()


def jerk(result: RunResult) -> np.ndarray:
    """Longitudinal jerk (m/s3) of the low-passed vehicle acceleration, at every sample."""
    return np.concatenate([part for _, part in jerk_parts(result)])


def energy_account(result: RunResult) -> dict:
    """Engine work = losses + stored energy change, the clutch losses counted as heat (what the
    clutch parts hold now plus what went to ambient), and the heat account of the clutches."""
    engine_work = change(result, "engine_work")
    mechanical = sum(change(result, n) for n in ("sync_loss", "gearbox_loss", "damper_loss", "road_loss", "brake_loss"))
    clutch_heat = change(result, "clutch1_loss") + change(result, "clutch2_loss")
    heat_stored, heat_to_ambient = change(result, "heat_stored"), change(result, "heat_to_ambient")
    dissipated = mechanical + heat_to_ambient
    stored = change(result, "stored_energy") + heat_stored
    imbalance = engine_work - dissipated - stored
    throughput = max(abs(engine_work), dissipated, abs(stored), 1e-12)
    return {"engine_work": engine_work, "dissipated": dissipated, "stored_change": stored,
            "imbalance": imbalance, "imbalance_ratio": imbalance / throughput, "throughput": throughput,
            "heat": {"from_clutches": clutch_heat, "stored_change": heat_stored, "to_ambient": heat_to_ambient,
                     "imbalance": clutch_heat - heat_stored - heat_to_ambient}}


SHIFT_TAIL_S = 0.15     # a shift's window runs on this long after lock-up (the lock-up shock is in it)
SETTLE_S = 0.3          # a run that starts moving in gear: run metrics start after this


def _shafts(shift: ShiftSummary) -> tuple[str, str]:
    """Signal-name prefixes of the off-going and on-coming clutch."""
    def clutch(gear: int) -> str:
        return "clutch2" if shaft_of(gear) == "even" else "clutch1"
    return clutch(shift["from_gear"]), clutch(shift["to_gear"])


def shift_window(result: RunResult, shift: ShiftSummary, until_s: float) -> tuple[int, int] | None:
    """First and last sample of a shift's window: its start to lock-up plus SHIFT_TAIL_S, never
    into the next shift (`until_s`); None if no sample lies in it."""
    times = result.times
    end = shift["end_s"] if shift["end_s"] is not None else times.last
    first, stop = times.first_from(shift["start_s"]), times.first_after(min(end + SHIFT_TAIL_S, until_s))
    return (first, stop - 1) if stop > first else None


def shift_quality(result: RunResult, shift: ShiftSummary, window: tuple[int, int], peak_jerk: float) -> ShiftQuality:
    """Quality of one shift inside its window (`shift_window`; its peak jerk given): VDV of the
    change of acceleration, energy per clutch, engine flare, torque-phase dip of the output torque
    and tie-up (torque the off-going clutch carries against the on-coming one). Reads the window's
    samples only."""
    times = result.times
    first, last = window
    end = shift["end_s"] if shift["end_s"] is not None else times.last
    off, on = _shafts(shift)

    def part(name: str, start: int, stop: int) -> np.ndarray:
        return result.signal_part(name, start, stop)

    acceleration = part("vehicle_acceleration", first, last + 1)
    engine = part("engine_speed", first, last + 1)
    # flare, up to lock-up: in an upshift the engine running away above the old gear's speed, in a
    # downshift overshooting the new gear's
    during = times.first_from(shift["start_s"]), times.first_after(end)
    shaft = "solid_shaft_speed" if (off if shift["direction"] == "up" else on) == "clutch1" else "hollow_shaft_speed"
    if during[1] > during[0]:
        reference = part(shaft, *during)
        flare = max(float(np.max(part("engine_speed", *during) - reference)), 0.0)
    else:
        reference, flare = part(shaft, first, last + 1), 0.0
    off_torque, on_torque = part(f"{off}_torque", first, last + 1), part(f"{on}_torque", first, last + 1)
    opposed = (np.sign(off_torque) * np.sign(on_torque) < 0)
    tie_up = float(np.max(np.minimum(np.abs(off_torque), np.abs(on_torque))[opposed])) if np.any(opposed) else 0.0
    quality: ShiftQuality = {
        "peak_jerk_mps3": peak_jerk,
        "vdv": vibration_dose_value(acceleration - acceleration[0], result.sample_s),
        "clutch1_energy_J": value_at(result, "clutch1_loss", last) - value_at(result, "clutch1_loss", first),
        "clutch2_energy_J": value_at(result, "clutch2_loss", last) - value_at(result, "clutch2_loss", first),
        "engine_flare_rpm": flare * RAD_S_TO_RPM,
        "engine_flare_ratio": flare / max(float(np.max(np.abs(reference))), 1e-6),
        "tie_up_Nm": tie_up,
        "min_engine_speed_rpm": float(np.min(engine) * RAD_S_TO_RPM),
        "max_engine_speed_rpm": float(np.max(engine) * RAD_S_TO_RPM),
    }
    torque_phase = [p for p in shift["phases"] if p["phase"] == "torque_phase"]
    if torque_phase and shift["torque_phase_s"] is not None:
        start = torque_phase[0]["start_s"]
        phase = times.first_from(start), times.first_after(start + shift["torque_phase_s"])
        at_start = value_at(result, "output_shaft_torque", first)
        if abs(at_start) > 1e-6 and phase[1] > phase[0]:
            quality["torque_phase_min_output_torque_ratio"] = float(
                np.min(part("output_shaft_torque", *phase) * np.sign(at_start)) / abs(at_start))
    return quality


def _jerk_peaks(result: RunResult, settled_from: int,
                windows: list[tuple[int, int] | None]) -> tuple[float, list[float]]:
    """Peak |jerk| from sample `settled_from` on, and in each shift window, in one pass over the
    jerk (nan and zeros for a run of 2 samples or fewer, which has no jerk)."""
    peaks = [0.0 if window is None else -math.inf for window in windows]
    if len(result.times) <= 2:
        return float("nan"), [0.0 for _ in windows]
    settled = -math.inf
    for start, part in jerk_parts(result):
        stop = start + len(part)
        magnitude = np.abs(part)
        if stop > settled_from:
            settled = max(settled, float(np.max(magnitude[max(settled_from - start, 0):])))
        for k, window in enumerate(windows):
            if window is not None and window[0] < stop and window[1] >= start:
                inside = magnitude[max(window[0] - start, 0):window[1] + 1 - start]
                peaks[k] = max(peaks[k], float(np.max(inside)))
    return settled, peaks


def coarse_samples(result: RunResult) -> str | None:
    """What a record step coarser than the step does to the metrics (None at every step)."""
    dt, step = result.sample_s, result.scenario.step_s
    if dt <= step * (1 + 1e-9):
        return None
    return (f"outputs kept every {dt:g} s, the step is {step:g} s: the jerk, the VDV and the engine flare "
            f"come from those samples and read low (a shift's jerk lasts tens of ms); record every step "
            f"(record_step_s = step_s) to judge shift quality")


def compute_metrics(result: RunResult, rating: RatingModel = NO_RATING) -> dict:
    """The metrics.json content of a run, read part by part (filters.METRIC_ROWS samples at a time): the
    memory they take does not grow with the run's length. Its driveability events are graded by
    `rating` (by default they are not: docs/driveability.md)."""
    scenario = result.scenario
    dt, times = result.sample_s, result.times
    samples = len(times)
    settle_s = SETTLE_S if scenario.start_speed_kmh > 0 else 0.0
    settled_from = times.first_from(min(settle_s, times.last))
    engine_range = extremes(result, "engine_speed")
    output_torque_range = extremes(result, "output_shaft_torque")
    vdv = float(sum(np.sum(result.signal_part("vehicle_acceleration", first, stop) ** 4)
                    for first, stop in parts(settled_from, samples)) * dt) ** 0.25
    shifts = [cast(ShiftMetrics, dict(s)) for s in result.shifts]  # (copies: the quality is added)
    windows = [shift_window(result, shift, shifts[k + 1]["start_s"] if k + 1 < len(shifts) else math.inf)
               for k, shift in enumerate(shifts)]
    peak_jerk, shift_peaks = _jerk_peaks(result, settled_from, windows)
    for shift, window, peak in zip(shifts, windows, shift_peaks, strict=True):
        if window is not None:
            shift.update(shift_quality(result, shift, window, peak))
    start_gear = scenario.start_gear if scenario.start_speed_kmh > 0 else (scenario.start_gear or 1)
    metrics = {
        "scenario": scenario.name,
        "status": result.status,
        "error": result.error,
        "refused": result.refusals,
        "simulated_s": times.last,
        "wall_s": result.wall_s,
        "settle_s": settle_s,
        "sample_s": dt,
        "coarse_samples": coarse_samples(result),
        "shifts": shifts,
        "shift_count": sum(1 for s in shifts if s["completed"]),
        "peak_jerk_mps3": peak_jerk,
        "shift_peak_jerk_mps3": max((s.get("peak_jerk_mps3", 0.0) for s in shifts), default=0.0),
        "vdv": vdv,
        "clutch1_energy_J": value_at(result, "clutch1_loss", -1),
        "clutch2_energy_J": value_at(result, "clutch2_loss", -1),
        "max_clutch1_temperature_C": extremes(result, "clutch1_temperature")[1] - 273.15,
        "max_clutch2_temperature_C": extremes(result, "clutch2_temperature")[1] - 273.15,
        "max_engine_speed_rpm": engine_range[1] * RAD_S_TO_RPM,
        "fuel_g": value_at(result, "fuel_mass", -1) * 1e3,
        "engine_flare_rpm": max((s.get("engine_flare_rpm", 0.0) for s in shifts), default=0.0),
        "max_tie_up_Nm": max((s.get("tie_up_Nm", 0.0) for s in shifts), default=0.0),
        "min_engine_speed_rpm": engine_range[0] * RAD_S_TO_RPM,
        "max_output_torque_Nm": output_torque_range[1],
        "min_output_torque_Nm": output_torque_range[0],
        "final_vehicle_speed_kmh": value_at(result, "vehicle_speed", -1) * 3.6,
        "roll_back_m": roll_back(result),
        "gears_reached": sorted({start_gear} | {s["to_gear"] for s in shifts if s["completed"]}),
    }
    metrics["energy_J"] = energy_account(result)
    metrics["clutch_protection"] = result.clutch_protection  # the TCU's warnings and protections, with times
    # said, not silent: what the vehicle file left to the Modelica model
    metrics["parameters_at_model_defaults"] = result.model_defaults
    if scenario.mode == "drive" and scenario.start_speed_kmh <= 0:
        metrics["lock_time_s"] = result.lock_time_s
    if scenario.mode == "creep":
        metrics["creep"] = creep_metrics(result)
    if scenario.cycle is not None:
        cycle = cycle_metrics(result, shifts)
        measured = against_measured(cycle, scenario.vehicle.measured, scenario.vehicle.measured_source)
        if measured is not None:
            cycle["against_measured"] = measured
        metrics["cycle"] = cycle
    else:
        figures = _acceleration(result)
        if figures is not None:
            metrics["acceleration"] = figures
    metrics["driveability"] = run_driveability(result, rating)
    return metrics


def creep_metrics(result: RunResult) -> dict:
    """How well creep held its speed over the second half of the run."""
    target = result.scenario.calibration.drive_off.creep_speed_kmh
    times = result.times
    settled = times.first_from(min(0.5 * result.scenario.duration_s, times.last))
    total = squares = 0.0
    worst, least_slip = -math.inf, math.inf
    for first, stop in parts(settled, len(times)):
        speed = result.signal_part("vehicle_speed", first, stop)
        error = speed * 3.6 - target
        total += np.sum(speed)
        squares += np.sum(error**2)
        worst = max(worst, float(np.max(np.abs(error))))
        least_slip = min(least_slip, float(np.min(np.abs(result.signal_part("clutch1_slip_speed", first, stop)))))
    count = len(times) - settled
    return {"target_kmh": target, "mean_speed_kmh": float(total / count * 3.6),
            "max_abs_speed_error_kmh": worst, "rms_speed_error_kmh": float(np.sqrt(squares / count)),
            "min_clutch1_slip_rad_s": least_slip}


def _acceleration(result: RunResult) -> dict | None:
    """The performance figures, from the samples of the pedal's time on the floor (and one either side)."""
    times, throttle = result.times, result.scenario.throttle
    span = floored_span(throttle, times.last)
    if span is None:
        return None
    first, stop = max(times.first_after(span[0]) - 1, 0), min(times.first_after(span[1]) + 1, len(times))
    return acceleration_metrics(times.part(first, stop), result.signal_part("vehicle_speed", first, stop),
                                throttle, times.last)


def roll_back(result: RunResult) -> float:
    """Largest distance (m) the car rolled against the direction of its gear before driving off."""
    direction = -1.0 if result.scenario.start_gear < 0 else 1.0
    lowest, carried = math.inf, None
    for first, stop in parts(0, len(result.times)):
        along = direction * result.signal_part("vehicle_speed", first, stop)
        running = running_sum(along, carried)
        carried = float(running[-1])
        lowest = min(lowest, float(np.min(running * result.sample_s)))
    return max(0.0, -lowest)
