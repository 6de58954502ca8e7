"""A car's shift schedule from its data: the base calibration's lines, held at the engine speeds
they have on the base car, put on the car's gears, final drives and tyre; the lines of the
pedals that drive the engine towards its rev limiter moved down so that the engine, still
accelerating through the torque phase (the off-going clutch locked), reaches the limiter's first
cut no sooner than the phase ends; the downshift lines kept below the upshift lines (hysteresis)
and low enough that the engine, held in the lower gear for the minimum gear time at that pedal,
then through a torque phase, stays short of the cut;
and the mass the TCU assumes the car's own (its test mass, the EPA's equivalent test weight, less
the 300 lb of the loaded vehicle weight, 40 CFR 86.1803-01); the clutches' actuator and launch
limits in proportion to the engines' peak torques (within what the car's clutches can carry), and
the launch's slip speeds in inverse proportion to them (the base car's slip power).

The engine's rise in the torque phase is the car's full-load acceleration in the gear at the
pedal's share of full load (the torque-based pedal map: the pedal is a fraction of full load):
a = G/r (p T_full(w) G/r - F_road(v)) / (m + J_w/r^2 + J_engine G^2/r^2), times the phase's time.
`dct-cosim design-schedule` writes the car's calibration file from a base one."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dct_cosim.files import ScenarioError, read_toml_file, write_atomic
from dct_cosim.inputs.calibration_file import full_load_curve
from dct_cosim.inputs.vehicle import POUND, Vehicle
from dct_cosim.road import road_load

RPM = math.pi / 30.0
LOADED_VEHICLE_WEIGHT_LB = 300.0   # the test weight's load above the curb weight (40 CFR 86.1803-01)
HYSTERESIS = 0.9                   # a downshift line at most this share of the upshift line below it
TORQUE_KEYS = (("clutch", "max_capacity_Nm"), ("launch", "max_capacity_Nm"))  # what scales with the engine


@dataclass
class Design:
    """The designed lines (km/h by gear, a value per throttle column) and what moved them."""

    upshift_kmh: dict[int, list[float]]
    downshift_kmh: dict[int, list[float]]
    vehicle_mass_kg: float
    torques_Nm: dict[tuple[str, str], float]   # (table, key): the clutch torques scaled to the engine's
    launch_speed_rpm: list[list[float]]         # [pedal, engine speed] of the launch's designed slip speed
    limited: list[str]   # the lines the rev limiter moved, as 'gear n at throttle p: from x to y rpm'


def _kmh(vehicle: Vehicle, gear: int, engine_speed: float) -> float:
    return engine_speed / (vehicle.gear_ratio(gear) * vehicle.final_drive(gear)) * vehicle["vehicle.r_tire"] * 3.6


def _engine_speed(vehicle: Vehicle, gear: int, kmh: float) -> float:
    return kmh / 3.6 / vehicle["vehicle.r_tire"] * vehicle.gear_ratio(gear) * vehicle.final_drive(gear)


def engine_rise(vehicle: Vehicle, gear: int, speed: float, pedal: float, seconds: float) -> float:
    """How far (rad/s) the engine speeds up in a gear over a time at a pedal, from a speed."""
    p = vehicle.parameters
    r, overall = p["vehicle.r_tire"], vehicle.gear_ratio(gear) * vehicle.final_drive(gear)
    shaft = p["I2"] if gear % 2 == 0 else p["I3"]
    inertia = p["Ie"] + p["I1"] + shaft
    mass = p["vehicle.m"] + p.get("vehicle.J_wheels", 0.0) / r**2 + inertia * overall**2 / r**2
    v = speed / overall * r
    drag_area = p.get("vehicle.c_d", 0.0) * p.get("vehicle.area", 0.0)
    road, _ = road_load(p["vehicle.m"], p.get("vehicle.f_roll", 0.0), drag_area, p.get("vehicle.rho_air", 1.2),
                        p.get("vehicle.v_roll", 0.1), r, v, 0.0, f_speed=p.get("vehicle.f_speed", 0.0))
    force = (pedal * full_load_curve(vehicle)(speed) * overall - road) / r
    return max(force / mass, 0.0) * overall / r * seconds


def design_schedule(vehicle: Vehicle, base_vehicle: Vehicle, base: dict, path: Path) -> Design:
    """The car's lines from the base calibration's (its TOML data) on the base car."""
    schedule = base.get("schedule", {})
    try:
        throttle = [float(x) for x in schedule["throttle"]]
        base_up = {int(g): [float(v) for v in row] for g, row in schedule["upshift_kmh"].items()}
        base_down = {int(g): [float(v) for v in row] for g, row in schedule["downshift_kmh"].items()}
        torque_phase_s = float(base["power_on_upshift"]["off_going_torque_ratio"][-1][0])
        min_gear_s = float(schedule["min_gear_time_s"])
    except (KeyError, TypeError, ValueError) as bad:
        raise ScenarioError(f"{path}: expected a calibration with [schedule] throttle, upshift_kmh, downshift_kmh, "
                            f"min_gear_time_s and [power_on_upshift] off_going_torque_ratio ({bad})") from bad
    p = vehicle.parameters
    cut = p["engine.w_limit"] - p["engine.w_limit_band"]   # where the limiter's first cylinder goes
    top, base_top = vehicle.gearbox.top_gear, base_vehicle.gearbox.top_gear
    def below_cut(gear: int, start: float, pedal: float, seconds: float) -> float:
        """The highest engine speed, at most `start`, from which the engine stays below the cut for
        `seconds` at the pedal in the gear."""
        speed = start
        for _ in range(20):
            speed = min(start, cut - engine_rise(vehicle, gear, speed, pedal, seconds))
        return speed

    up: dict[int, list[float]] = {}
    limited = []
    for gear in range(1, top):
        source = min(gear, base_top - 1)
        row = []
        for column, kmh in enumerate(base_up[source]):
            speed = _engine_speed(base_vehicle, source, kmh)
            # the shift begins no later than the torque phase leaves the engine short of the cut
            designed = below_cut(gear, speed, throttle[column], torque_phase_s)
            if designed < speed - 1.0:
                limited.append(f"{gear}-{gear + 1} at throttle {throttle[column]:g}: {speed / RPM:.0f} -> "
                               f"{designed / RPM:.0f} rpm")
            row.append(round(_kmh(vehicle, gear, designed), 1))
        up[gear] = row
    down: dict[int, list[float]] = {}
    for gear in range(2, top + 1):
        source = min(gear, base_top)
        row = []
        for column, kmh in enumerate(base_down[source]):
            speed = _engine_speed(vehicle, gear - 1, _kmh(vehicle, gear, _engine_speed(base_vehicle, source, kmh)))
            # a downshift leaves room for the minimum time in the new gear and the next torque phase
            designed = below_cut(gear - 1, speed, throttle[column], min_gear_s + torque_phase_s)
            if designed < speed - 1.0:
                limited.append(f"{gear}-{gear - 1} at throttle {throttle[column]:g}: {speed / RPM:.0f} -> "
                               f"{designed / RPM:.0f} rpm in {gear - 1}")
            row.append(round(min(_kmh(vehicle, gear - 1, designed), HYSTERESIS * up[gear - 1][column]), 1))
        down[gear] = row
    mass = round(p["vehicle.m"] - LOADED_VEHICLE_WEIGHT_LB * POUND, 1)
    # the clutch torques in proportion to the engines' peak torques, within what the clutch can carry
    scale = _peak_torque(vehicle) / _peak_torque(base_vehicle)
    plant_limit = min(p.get("clutch1.tau_capacity_max", math.inf), p.get("clutch2.tau_capacity_max", math.inf))
    torques = {}
    for table, key in TORQUE_KEYS:
        value = base.get(table, {}).get(key)
        if isinstance(value, (int, float)):
            torques[table, key] = round(min(float(value) * scale, plant_limit), 1)
    # the launch slips the clutch at the pedal's engine speed: the same slip power as the base car's
    # at its engine's torque, never below the base's lowest speed (the idle's side of the launch)
    launch = [[float(pedal), float(rpm)] for pedal, rpm in base.get("launch", {}).get("engine_speed_rpm", [])]
    lowest = min((rpm for _, rpm in launch), default=0.0)
    launch = [[pedal, round(max(lowest, rpm / scale), 0)] for pedal, rpm in launch]
    return Design(up, down, mass, torques, launch, limited)


def _peak_torque(vehicle: Vehicle) -> float:
    return float(np.max(full_load_curve(vehicle).y))


def _table(name: str, lines: dict[int, list[float]]) -> str:
    return f"[schedule.{name}]\n" + "".join(f"{gear} = {row}\n" for gear, row in sorted(lines.items()))


def write_calibration(base_path: Path, design: Design, out: Path, note: str) -> None:
    """The base calibration file with the designed lines and mass, the rest as it was."""
    text = base_path.read_text(encoding="utf-8")
    for name, gear_lines in (("upshift_kmh", design.upshift_kmh), ("downshift_kmh", design.downshift_kmh)):
        section = re.compile(rf"^\[schedule\.{name}\][^\n]*\n(?:(?!\[)[^\n]*\n?)*", re.M)
        found = section.search(text)
        if found is None:
            raise ScenarioError(f"{base_path}: no [schedule.{name}] table to replace")
        text = text[:found.start()] + _table(name, gear_lines) + text[found.end():]
    for (table, key), value in {("drive_off", "vehicle_mass_kg"): design.vehicle_mass_kg, **design.torques_Nm}.items():
        section = re.compile(rf"^\[{table}\][^\n]*\n(?:(?!\[)[^\n]*\n?)*", re.M)
        found = section.search(text)
        if found is None or not re.search(rf"^{key} = [0-9.eE+-]+", found.group(0), flags=re.M):
            raise ScenarioError(f"{base_path}: no {table}.{key} to replace")
        body = re.sub(rf"^{key} = [0-9.eE+-]+", f"{key} = {value}", found.group(0), count=1, flags=re.M)
        text = text[:found.start()] + body + text[found.end():]
    if design.launch_speed_rpm:
        text, count = re.subn(r"^engine_speed_rpm = \[.*\]$", f"engine_speed_rpm = {design.launch_speed_rpm}", text,
                              count=1, flags=re.M)
        if count != 1:
            raise ScenarioError(f"{base_path}: no launch.engine_speed_rpm to replace")
    rows = text.splitlines(keepends=True)
    while rows and rows[0].startswith("#"):   # the base's own header gives way to the note
        rows.pop(0)
    header = "".join(f"# {line}\n" for line in note.splitlines())
    write_atomic(out, (header + "".join(rows)).encode("utf-8"))


def design_for(vehicle: Vehicle, base_vehicle: Vehicle, base_calibration: Path, out: Path) -> Design:
    """Design the car's schedule from a base calibration and write the car's calibration file."""
    design = design_schedule(vehicle, base_vehicle, read_toml_file(base_calibration), base_calibration)
    torques = ", ".join(f"{table}.{key} {value:g} N.m" for (table, key), value in design.torques_Nm.items())
    note = "\n".join([
        f"TCU calibration of {vehicle.path.name}, written by dct-cosim design-schedule from {base_calibration.name}",
        f"(the calibration of {base_vehicle.path.name}; docs/calibration.md says how): the shift lines at the base",
        "car's engine speeds on this car's gears, final drives and tyre, moved where the engine would reach",
        "its rev limiter; the mass the TCU assumes the test mass less 300 lb; the clutch torques scaled to",
        f"the engine's peak torque ({torques}), the launch's slip speeds in inverse proportion to it",
        f"({design.launch_speed_rpm}). Lines the rev limiter moved:",
        *(f"  {line}" for line in design.limited or ["none"]),
        "Everything else is the base calibration's, with its comments."])
    write_calibration(base_calibration, design, out, note)
    return design
