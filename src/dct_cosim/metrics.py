"""Shift-quality and run metrics from a run's time series."""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import partial

import numpy as np

from dct_cosim.cycles import CO2_PER_FUEL, FUEL_DENSITY, MILE, US_GALLON, Cycle, outside_band
from dct_cosim.driveability import NO_RATING, RatingModel, run_driveability
from dct_cosim.filters import JERK_FILTER_HZ, engaged_gear, lowpass_parts, parts, vibration_dose_value
from dct_cosim.gearbox import shaft_of
from dct_cosim.performance import acceleration_lines, acceleration_metrics, floored_span
from dct_cosim.result import RunResult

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


def _part(result: RunResult, start: int, stop: int, name: str) -> np.ndarray:
    return result.signal_part(name, start, stop)


def _value(result: RunResult, name: str, index: int) -> float:
    """One sample of a signal (negative counts from the end)."""
    if index < 0:
        index += len(result.times)
    return float(result.signal_part(name, index, index + 1)[0])


def _change(result: RunResult, name: str) -> float:
    return _value(result, name, -1) - _value(result, name, 0)


def _running_sum(values: np.ndarray, carried: float | None) -> np.ndarray:
    """numpy's cumsum of a part, the parts before it summed into `carried`: the additions of the
    whole signal's cumsum, in its order."""
    return np.cumsum(values) if carried is None else np.cumsum(np.concatenate(([carried], values)))[1:]


def _range(result: RunResult, name: str, start: int = 0) -> tuple[float, float]:
    """Least and greatest value of a signal from sample `start` on."""
    lows, highs = [], []
    for first, stop in parts(start, len(result.times)):
        part = result.signal_part(name, first, stop)
        lows.append(float(np.min(part)))
        highs.append(float(np.max(part)))
    return min(lows), max(highs)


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


SHIFT_TAIL_S = 0.15     # a shift's window runs on this long after lock-up (the lock-up shock is in it)
SETTLE_S = 0.3          # a run that starts moving in gear: run metrics start after this


def _shafts(shift: dict) -> tuple[str, str]:
    """Signal-name prefixes of the off-going and on-coming clutch."""
    def clutch(gear: int) -> str:
        return "clutch2" if shaft_of(gear) == "even" else "clutch1"
    return clutch(shift["from_gear"]), clutch(shift["to_gear"])


def shift_window(result: RunResult, shift: dict, until_s: float) -> tuple[int, int] | None:
    """First and last sample of a shift's window: its start to lock-up plus SHIFT_TAIL_S, never
    into the next shift (`until_s`); None if no sample lies in it."""
    times = result.times
    end = shift["end_s"] if shift["end_s"] is not None else times.last
    first, stop = times.first_from(shift["start_s"]), times.first_after(min(end + SHIFT_TAIL_S, until_s))
    return (first, stop - 1) if stop > first else None


def shift_quality(result: RunResult, shift: dict, window: tuple[int, int], peak_jerk: float) -> dict:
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
    quality = {
        "peak_jerk_mps3": peak_jerk,
        "vdv": vibration_dose_value(acceleration - acceleration[0], result.sample_s),
        "clutch1_energy_J": _value(result, "clutch1_loss", last) - _value(result, "clutch1_loss", first),
        "clutch2_energy_J": _value(result, "clutch2_loss", last) - _value(result, "clutch2_loss", first),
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
        at_start = _value(result, "output_shaft_torque", first)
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
    engine_range = _range(result, "engine_speed")
    output_torque_range = _range(result, "output_shaft_torque")
    vdv = float(sum(np.sum(result.signal_part("vehicle_acceleration", first, stop) ** 4)
                    for first, stop in parts(settled_from, samples)) * dt) ** 0.25
    shifts = [dict(s) for s in result.shifts]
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
        "clutch1_energy_J": _value(result, "clutch1_loss", -1),
        "clutch2_energy_J": _value(result, "clutch2_loss", -1),
        "max_clutch1_temperature_C": _range(result, "clutch1_temperature")[1] - 273.15,
        "max_clutch2_temperature_C": _range(result, "clutch2_temperature")[1] - 273.15,
        "max_engine_speed_rpm": engine_range[1] * RAD_S_TO_RPM,
        "fuel_g": _value(result, "fuel_mass", -1) * 1e3,
        "engine_flare_rpm": max((s.get("engine_flare_rpm", 0.0) for s in shifts), default=0.0),
        "max_tie_up_Nm": max((s.get("tie_up_Nm", 0.0) for s in shifts), default=0.0),
        "min_engine_speed_rpm": engine_range[0] * RAD_S_TO_RPM,
        "max_output_torque_Nm": output_torque_range[1],
        "min_output_torque_Nm": output_torque_range[0],
        "final_vehicle_speed_kmh": _value(result, "vehicle_speed", -1) * 3.6,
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


def cycle_metrics(result: RunResult, shifts: list[dict]) -> dict:
    """How the run followed its drive cycle, and what it cost: trace error, share of time outside
    the WLTP tolerance band, distance, fuel (l/100 km and US mpg) and CO2, by the cycle's phases too
    and, for the FTP-75, the bag-weighted composite; shifts by type, time in each gear, clutch
    energy and temperatures, the worst shift jerk. Read part by part."""
    cycle = result.scenario.cycle
    if cycle is None:
        raise ValueError(f"{result.scenario.name}: no drive cycle to take cycle metrics of")
    times = result.times
    samples = len(times)
    # the samples either side of each phase's start and end, where its distance and fuel are read
    kept = {0, samples - 1}
    for phase in cycle.phases:
        for t in (phase.start, phase.end):
            k = max(times.first_after(t) - 1, 0)
            kept |= {k, min(k + 1, samples - 1)}
    at = sorted(kept)
    travelled_at, squares, worst, outside, speed_sum, carried = {}, 0.0, 0.0, 0, 0.0, None
    in_gear: dict[int, int] = {}
    for first, stop in parts(0, samples):
        time = times.part(first, stop)
        speed = result.signal_part("vehicle_speed", first, stop)
        error_kmh = (speed - np.interp(time, cycle.time, cycle.speed)) * 3.6
        squares += np.sum(error_kmh**2)
        worst = max(worst, float(np.max(np.abs(error_kmh))))
        outside += int(np.sum(outside_band(time, speed, cycle)))
        speed_sum += np.sum(np.abs(speed))
        running = _running_sum(np.abs(speed), carried)
        carried = float(running[-1])
        travelled = running * (result.sample_s / 1000.0)
        travelled_at.update({k: float(travelled[k - first]) for k in at if first <= k < stop})
        gear, counts = np.unique(engaged_gear(partial(_part, result, first, stop)), return_counts=True)
        for g, n in zip(gear.tolist(), counts.tolist(), strict=True):
            in_gear[g] = in_gear.get(g, 0) + n
    distance_km = float(speed_sum * result.sample_s / 1000.0)
    fuel_kg = _value(result, "fuel_mass", -1)
    phases = phase_economy(cycle, np.array([times.at(k) for k in at]), np.array([travelled_at[k] for k in at]),
                           np.array([_value(result, "fuel_mass", k) for k in at]))
    kinds: dict[str, int] = {}
    for shift in shifts:
        if shift["completed"]:
            kinds[shift["kind"]] = kinds.get(shift["kind"], 0) + 1
    temperatures = [_range(result, f"clutch{n}_temperature")[1] for n in (1, 2)]
    return {
        "name": cycle.name,
        "trace_rms_error_kmh": float(np.sqrt(squares / samples)),
        "trace_max_error_kmh": worst,
        "outside_tolerance_share": outside / samples,
        "outside_tolerance_s": outside * result.sample_s,
        **economy(distance_km, fuel_kg),
        "phases": phases,
        **({"ftp75_composite": ftp75_composite(phases)} if set(FTP_BAGS) <= set(phases) else {}),
        "shifts": sum(kinds.values()),
        "shifts_by_kind": kinds,
        "time_in_gear_s": {str(g): in_gear[g] * result.sample_s for g in sorted(in_gear)},
        "clutch1_energy_kJ": _value(result, "clutch1_loss", -1) / 1e3,
        "clutch2_energy_kJ": _value(result, "clutch2_loss", -1) / 1e3,
        "peak_clutch_temperature_C": max(temperatures) - 273.15,
        "final_clutch_temperature_C": max(_value(result, "clutch1_temperature", -1),
                                          _value(result, "clutch2_temperature", -1)) - 273.15,
        "worst_shift_jerk_mps3": max((s.get("peak_jerk_mps3", 0.0) for s in shifts), default=0.0),
    }


FTP_BAGS = ("cold_transient", "stabilised", "hot_transient")
FTP_COLD_WEIGHT = 0.43  # 40 CFR 86.144, 1066.605: the cold-start UDDS (bags 1 and 2) weighs 0.43, the hot-start 0.57


def against_measured(cycle: dict, measured: dict[str, float], source: str) -> dict | None:
    """The model's figures against the car's measured ones for this cycle (the vehicle file's
    [measured]): mpg each, and the model's error (model / measured - 1); None if none measured."""
    name = cycle["name"]
    pairs = {}
    if f"{name}_mpg" in measured:
        composite = cycle.get("ftp75_composite")
        model = composite["mpg"] if composite else cycle["mpg"]
        pairs[name] = (model, measured[f"{name}_mpg"])
    for n, bag in enumerate(FTP_BAGS, 1):
        if name == "ftp75" and f"ftp75_bag{n}_mpg" in measured and bag in cycle["phases"]:
            pairs[f"bag{n}"] = (cycle["phases"][bag]["mpg"], measured[f"ftp75_bag{n}_mpg"])
    if not pairs:
        return None
    return {"source": source, **{key: {"model_mpg": model, "measured_mpg": value, "error": model / value - 1.0}
                                 for key, (model, value) in pairs.items()}}


def economy(distance_km: float, fuel_kg: float) -> dict:
    """Distance, fuel burnt and what it comes to: l/100 km, US mpg, CO2 per km and per mile."""
    driven = distance_km > 0
    return {"distance_km": distance_km,
            "fuel_g": fuel_kg * 1e3,
            "fuel_l_per_100km": fuel_kg / FUEL_DENSITY / distance_km * 100.0 if driven else float("nan"),
            "mpg": (distance_km / MILE) / (fuel_kg / FUEL_DENSITY / US_GALLON) if driven and fuel_kg > 0
            else float("nan"),
            "co2_g_per_km": fuel_kg * CO2_PER_FUEL * 1e3 / distance_km if driven else float("nan"),
            "co2_g_per_mile": fuel_kg * CO2_PER_FUEL * 1e3 / distance_km * MILE if driven else float("nan")}


def phase_economy(cycle: Cycle, time: np.ndarray, travelled_km: np.ndarray, fuel_kg: np.ndarray) -> dict:
    """The economy of each of the cycle's phases (a phase in parts summed), from the distance and
    fuel at its start and end; `complete` says whether the run drove all of it."""
    distance: dict[str, float] = {}
    fuel: dict[str, float] = {}
    complete: dict[str, bool] = {}
    for phase in cycle.phases:
        at_start, at_end = (np.interp(t, time, travelled_km) for t in (phase.start, phase.end))
        fuel_start, fuel_end = (np.interp(t, time, fuel_kg) for t in (phase.start, phase.end))
        distance[phase.name] = distance.get(phase.name, 0.0) + float(at_end - at_start)
        fuel[phase.name] = fuel.get(phase.name, 0.0) + float(fuel_end - fuel_start)
        complete[phase.name] = complete.get(phase.name, True) and bool(time[-1] >= phase.end - 1e-9)
    return {name: {**economy(distance[name], fuel[name]), "complete": complete[name]} for name in distance}


def ftp75_composite(phases: dict) -> dict:
    """The FTP-75's bag-weighted figures (40 CFR 1066.605, 600.113): per mile, 0.43 of the cold-start
    UDDS (bags 1 and 2) and 0.57 of the hot-start one (bags 3 and 2); mpg is one over the weighted
    gallons per mile. Not a figure (nan) unless the run drove all three bags."""
    cold, stable, hot = (phases[name] for name in FTP_BAGS)
    if not (cold["complete"] and stable["complete"] and hot["complete"]):
        nan = float("nan")
        return {"complete": False, "mpg": nan, "fuel_l_per_100km": nan, "co2_g_per_mile": nan,
                "cold_start_extra_fuel": nan}
    # kg of fuel per mile of the cold-start and of the hot-start UDDS, weighted
    cold_udds = (cold["fuel_g"] + stable["fuel_g"]) / 1e3 / ((cold["distance_km"] + stable["distance_km"]) / MILE)
    hot_udds = (hot["fuel_g"] + stable["fuel_g"]) / 1e3 / ((hot["distance_km"] + stable["distance_km"]) / MILE)
    fuel_per_mile = FTP_COLD_WEIGHT * cold_udds + (1.0 - FTP_COLD_WEIGHT) * hot_udds
    gallons_per_mile = fuel_per_mile / FUEL_DENSITY / US_GALLON
    # the cold start's cost: bag 1 against bag 3, the same 505 s driven warm
    cold_start = (cold["fuel_g"] / cold["distance_km"]) / (hot["fuel_g"] / hot["distance_km"]) - 1.0
    return {"complete": True, "mpg": 1.0 / gallons_per_mile,
            "fuel_l_per_100km": gallons_per_mile * US_GALLON / MILE * 100.0,
            "co2_g_per_mile": fuel_per_mile * CO2_PER_FUEL * 1e3, "cold_start_extra_fuel": cold_start}


def roll_back(result: RunResult) -> float:
    """Largest distance (m) the car rolled against the direction of its gear before driving off."""
    direction = -1.0 if result.scenario.start_gear < 0 else 1.0
    lowest, carried = math.inf, None
    for first, stop in parts(0, len(result.times)):
        along = direction * result.signal_part("vehicle_speed", first, stop)
        running = _running_sum(along, carried)
        carried = float(running[-1])
        lowest = min(lowest, float(np.min(running * result.sample_s)))
    return max(0.0, -lowest)


def phase_lines(cycle: dict) -> list[str]:
    """The summary's lines on a cycle's phases and its regulation's composite."""
    phases = [f"{name.replace('_', ' ')} {p['fuel_l_per_100km']:.2f} l/100 km, {p['mpg']:.1f} mpg"
              + ("" if p["complete"] else " (not driven to its end)") for name, p in cycle["phases"].items()]
    lines = [f"  phases: {'; '.join(phases)}"] if phases else []
    composite = cycle.get("ftp75_composite")
    if composite and composite["complete"]:
        lines.append(f"  FTP-75 composite (bags weighted 0.43/0.57): {composite['mpg']:.1f} mpg, "
                     f"{composite['fuel_l_per_100km']:.2f} l/100 km, CO2 {composite['co2_g_per_mile']:.0f} g/mi; "
                     f"bag 1 burns {100 * composite['cold_start_extra_fuel']:+.1f} % against bag 3")
    measured = cycle.get("against_measured")
    if measured:
        parts = [f"{key} {m['model_mpg']:.1f} mpg against {m['measured_mpg']:.1f} ({100 * m['error']:+.1f} %)"
                 for key, m in measured.items() if key != "source"]
        lines.append(f"  against the car ({measured['source']}): {'; '.join(parts)}")
    return lines


def summary_text(metrics: dict) -> str:
    """The run's summary as the CLI prints it: status, wall time, launch, shifts, creep, cycle, energies."""
    lines = [f"scenario {metrics['scenario']}: {metrics['status']}"
             + (f" ({metrics['error']})" if metrics["error"] else ""),
             f"  simulated {metrics['simulated_s']:.3f} s in {metrics['wall_s']:.2f} s wall"]
    if metrics.get("lock_time_s") is not None:
        lines.append(f"  launch: CL1 locked at {metrics['lock_time_s']:.3f} s")
    cycle = metrics.get("cycle")
    if cycle:
        kinds = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in sorted(cycle["shifts_by_kind"].items()))
        lines += [f"  {cycle['name']}: {cycle['distance_km']:.2f} km, trace error RMS "
                  f"{cycle['trace_rms_error_kmh']:.2f} km/h, max {cycle['trace_max_error_kmh']:.2f} km/h, "
                  f"outside the tolerance band {100 * cycle['outside_tolerance_share']:.2f} % of the time",
                  f"  fuel {cycle['fuel_l_per_100km']:.2f} l/100 km ({cycle['mpg']:.1f} mpg), CO2 "
                  f"{cycle['co2_g_per_km']:.0f} g/km; {cycle['shifts']} shifts ({kinds}); worst shift jerk "
                  f"{cycle['worst_shift_jerk_mps3']:.1f} m/s3",
                  *phase_lines(cycle),
                  f"  clutch energy CL1 {cycle['clutch1_energy_kJ']:.0f} kJ, CL2 {cycle['clutch2_energy_kJ']:.0f} kJ; "
                  f"clutch temperature peak {cycle['peak_clutch_temperature_C']:.0f} degC, final "
                  f"{cycle['final_clutch_temperature_C']:.0f} degC"]
    shifts = metrics["shifts"] if not cycle else []  # a cycle's hundreds of shifts are in metrics.json
    for shift in shifts:
        state = "" if shift["completed"] else f" ({shift['outcome']})"
        lines.append(f"  shift {shift['from_gear']}-{shift['to_gear']} ({shift['kind'].replace('_', ' ')}"
                     f"{', skip' if shift['skip'] else ''}) at {shift['start_s']:.3f} s: "
                     f"torque phase {_s(shift['torque_phase_s'])}, inertia phase {_s(shift['inertia_phase_s'])}, "
                     f"total {_s(shift['duration_s'])}, jerk {shift.get('peak_jerk_mps3', 0.0):.1f} m/s3, "
                     f"flare {shift.get('engine_flare_rpm', 0.0):.0f} rpm{state}")
    if "creep" in metrics:
        creep = metrics["creep"]
        lines.append(f"  creep: {creep['mean_speed_kmh']:.2f} km/h (target {creep['target_kmh']:.1f}), "
                     f"max error {creep['max_abs_speed_error_kmh']:.2f} km/h")
    if "acceleration" in metrics:
        lines += acceleration_lines(metrics["acceleration"])
    lines.append(f"  clutch energy CL1 {metrics['clutch1_energy_J'] / 1e3:.2f} kJ, "
                 f"CL2 {metrics['clutch2_energy_J'] / 1e3:.2f} kJ; peak jerk {metrics['peak_jerk_mps3']:.1f} m/s3; "
                 f"min engine speed {metrics['min_engine_speed_rpm']:.0f} rpm")
    if "driveability" in metrics:
        lines += driveability_lines(metrics["driveability"])
    if metrics["parameters_at_model_defaults"]:
        lines.append(f"  {len(metrics['parameters_at_model_defaults'])} FMU parameters not in the vehicle file "
                     "ran at their Modelica defaults (listed in metrics.json)")
    return "\n".join(lines)


def driveability_lines(report: dict) -> list[str]:
    """The run summary's lines: one per event class (count; worst and mean grade, and what limits
    the worst, where rated)."""
    if report.get("skipped"):
        return [f"  driveability: not rated ({report['skipped']})"]
    lines = []
    for name, entry in report["classes"].items():
        label = name.replace("_", " ")
        if entry["rated"]:
            lines.append(f"  {label}: {entry['count']}, worst grade {entry['worst']:.1f} at "
                         f"{entry['worst_start_s']:.2f} s ({entry['limited_by']}), mean {entry['mean']:.1f}")
        else:
            lines.append(f"  {label}: {entry['count']}, unrated")
    if lines and not any(entry["rated"] for entry in report["classes"].values()):
        return ["  driveability events, unrated (no rating model given: docs/driveability.md): "
                + ", ".join(f"{entry['count']} {name.replace('_', ' ')}" for name, entry in report["classes"].items())]
    return ["  driveability:"] + lines if lines else []


def _s(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f} s"
