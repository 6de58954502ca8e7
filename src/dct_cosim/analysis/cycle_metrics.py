"""A drive cycle's figures: how the run followed the trace (error, the share of time outside the
tolerance band), distance, fuel and CO2 by the regulation's phases, the FTP-75's bag-weighted
composite, time in gear, clutch energy and temperatures, against the car's measured results."""

from __future__ import annotations

from functools import partial

import numpy as np

from dct_cosim.analysis.filters import engaged_gear, parts
from dct_cosim.analysis.series import extremes, running_sum, value_at
from dct_cosim.control.shift_record import ShiftMetrics
from dct_cosim.cosim.result import RunResult
from dct_cosim.inputs.cycles import CO2_PER_FUEL, FUEL_DENSITY, MILE, US_GALLON, Cycle, outside_band


def cycle_metrics(result: RunResult, shifts: list[ShiftMetrics]) -> dict:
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
        running = running_sum(np.abs(speed), carried)
        carried = float(running[-1])
        travelled = running * (result.sample_s / 1000.0)
        travelled_at.update({k: float(travelled[k - first]) for k in at if first <= k < stop})
        gear, counts = np.unique(engaged_gear(partial(result.signal_part, start=first, stop=stop)), return_counts=True)
        for g, n in zip(gear.tolist(), counts.tolist(), strict=True):
            in_gear[g] = in_gear.get(g, 0) + n
    distance_km = float(speed_sum * result.sample_s / 1000.0)
    fuel_kg = value_at(result, "fuel_mass", -1)
    phases = phase_economy(cycle, np.array([times.at(k) for k in at]), np.array([travelled_at[k] for k in at]),
                           np.array([value_at(result, "fuel_mass", k) for k in at]))
    kinds: dict[str, int] = {}
    for shift in shifts:
        if shift["completed"]:
            kinds[shift["kind"]] = kinds.get(shift["kind"], 0) + 1
    temperatures = [extremes(result, f"clutch{n}_temperature")[1] for n in (1, 2)]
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
        "clutch1_energy_kJ": value_at(result, "clutch1_loss", -1) / 1e3,
        "clutch2_energy_kJ": value_at(result, "clutch2_loss", -1) / 1e3,
        "peak_clutch_temperature_C": max(temperatures) - 273.15,
        "final_clutch_temperature_C": max(value_at(result, "clutch1_temperature", -1),
                                          value_at(result, "clutch2_temperature", -1)) - 273.15,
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
