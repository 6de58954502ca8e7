"""A run's summary as the CLI prints it, from its metrics.json content: status, launch, shifts,
creep, the drive cycle and its phases, energies, the driveability events by class."""

from __future__ import annotations

from dct_cosim.analysis.performance import acceleration_lines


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
