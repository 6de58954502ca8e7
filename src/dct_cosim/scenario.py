"""Scenario, vehicle and calibration files (TOML), validated up front.

Every problem is reported as one ScenarioError that names the file, the key, what was
expected and what was found. Paths inside a file are relative to that file.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dct_cosim.control.calibration import (
    RPM,
    Calibration,
    ClutchLimits,
    Driveability,
    DriveOff,
    Limits,
    Schedule,
    ShiftType,
    Synchronizer,
)
from dct_cosim.control.driver import FollowerGains
from dct_cosim.control.shifts import SEQUENCES
from dct_cosim.control.tables import Table1D
from dct_cosim.cycles import KMH, Cycle, CycleError, load_cycle

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios"
DEFAULT_SCENARIO = SCENARIO_DIR / "upshift_1_2.toml"


class ScenarioError(ValueError):
    """A scenario, vehicle or calibration file is malformed."""


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return f"{type(value).__name__} {value!r}"


def _finite_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


class _Table:
    """A TOML table being read: remembers the file and the dotted path for messages."""

    def __init__(self, data: dict, path: Path, prefix: str = "") -> None:
        self.data, self.path, self.prefix = data, path, prefix
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def error(self, name: str, expected: str, found: Any = None, missing: bool = False) -> ScenarioError:
        if missing:
            return ScenarioError(f"{self.path}: key '{self.key(name)}': expected {expected}, found nothing (missing)")
        return ScenarioError(f"{self.path}: key '{self.key(name)}': expected {expected}, found {_describe(found)}")

    def get(self, name: str, kind: str, default: Any = ..., check: Callable[[Any], bool] | None = None,
            expected: str | None = None) -> Any:
        self.used.add(name)
        if name not in self.data:
            if default is ...:
                raise self.error(name, expected or kind, missing=True)
            return default
        value = self.data[name]
        expectation = expected or kind
        if kind == "number":
            if not _finite_number(value):
                raise self.error(name, expectation, value)
            value = float(value)
        elif kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.error(name, expectation, value)
        elif kind == "string":
            if not isinstance(value, str):
                raise self.error(name, expectation, value)
        elif kind == "boolean":
            if not isinstance(value, bool):
                raise self.error(name, expectation, value)
        elif kind == "table":
            if not isinstance(value, dict):
                raise self.error(name, expectation, value)
            return _Table(value, self.path, f"{self.key(name)}.")
        elif kind == "numbers":
            if not isinstance(value, list) or not value or not all(_finite_number(v) for v in value):
                raise self.error(name, expectation, value)
            value = [float(v) for v in value]
        elif kind == "pairs":
            if not isinstance(value, list) or not value or not all(
                    isinstance(p, list) and len(p) == 2 and all(
                        isinstance(v, (int, float)) and not isinstance(v, bool) for v in p) for p in value):
                raise self.error(name, expectation, value)
            value = [(float(a), float(b)) for a, b in value]
            if any(b[0] <= a[0] for a, b in zip(value, value[1:], strict=False)):
                raise self.error(name, f"{expectation} with strictly increasing times", value)
        else:  # pragma: no cover - programming error
            raise AssertionError(kind)
        if check is not None and not check(value):
            raise self.error(name, expectation, value)
        return value

    def file(self, name: str) -> Path:
        relative = self.get(name, "string", expected="a path to a TOML file")
        target = (self.path.parent / relative).resolve()
        if not target.is_file():
            why = "is a folder" if target.is_dir() else "does not exist"
            raise ScenarioError(f"{self.path}: key '{self.key(name)}': expected an existing file, "
                                f"found '{relative}' ({target} {why})")
        return target

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ScenarioError(f"{self.path}: unknown key '{self.key(unknown[0])}' "
                                f"(expected one of: {', '.join(sorted(self.used))})")


def read_toml_file(path: Path, error: type[ValueError] = ScenarioError) -> dict:
    """A TOML document, or one error naming the file: missing, a folder, not UTF-8 text (a
    byte-order mark is accepted, as editors on Windows write one), not TOML."""
    if path.is_dir():
        raise error(f"{path}: is a folder, expected a TOML file")
    if not path.is_file():
        raise error(f"{path}: file not found")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as bad:
        line = raw[:bad.start].count(b"\n") + 1
        raise error(f"{path}: line {line}: not UTF-8 text (byte 0x{raw[bad.start]:02x}); save the file as UTF-8") \
            from bad
    try:
        return copy.deepcopy(_parse_toml(text))
    except tomllib.TOMLDecodeError as bad:
        raise error(f"{path}: not valid TOML: {bad}") from bad


@functools.lru_cache(maxsize=64)
def _parse_toml(text: str) -> dict:
    """Parsed TOML by the file's text: a sweep loads the same vehicle and calibration files for
    every point, and parsing them was a quarter of a point's overhead (the caller gets a copy)."""
    return tomllib.loads(text)


def dump_toml(data: dict, prefix: str = "") -> str:
    """A small TOML writer for calibration data: tables, numbers, strings and nested lists."""
    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {type(v).__name__} to TOML")

    lines = [f"{json.dumps(k) if not k.replace('_', '').isalnum() else k} = {value(v)}"
             for k, v in data.items() if not isinstance(v, dict)]
    text = "\n".join(lines) + ("\n" if lines else "")
    for key, sub in data.items():
        if isinstance(sub, dict):
            name = f"{prefix}{key}"
            text += f"\n[{name}]\n" + dump_toml(sub, f"{name}.")
    return text


def _read_toml(path: Path, overrides: dict[str, Any] | None = None) -> dict:
    data = read_toml_file(path)
    for key, value in (overrides or {}).items():
        set_path(data, key, value, path)
    return data


_PATH_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def split_path(key: str) -> list[str | int]:
    """'power_on_upshift.off_going_torque_ratio[2][0]' -> ['power_on_upshift', 'off_going_torque_ratio', 2, 0]."""
    parts: list[str | int] = []
    for name, index in _PATH_PART.findall(key):
        parts.append(int(index) if index else name)
    return parts


def set_path(data: dict, key: str, value: Any, path: Path) -> None:
    """Replace an existing value in a TOML document by its dotted path (for sweeps)."""
    parts = split_path(key)
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        exists = (isinstance(node, dict) and isinstance(part, str) and part in node) or (
            isinstance(node, list) and isinstance(part, int) and part < len(node))
        if not exists:
            raise ScenarioError(f"{path}: no value at '{key}' to vary (stopped at {part!r})")
        if last:
            old = node[part]
            if isinstance(old, (dict, list)) or isinstance(old, bool) != isinstance(value, bool):
                raise ScenarioError(f"{path}: '{key}' holds {_describe(old)}, cannot set it to {value!r}")
            node[part] = value
        else:
            node = node[part]


def _in(low: float, high: float) -> Callable[[float], bool]:
    return lambda v: low <= v <= high


def _positive(v: float) -> bool:
    return v > 0


@dataclass
class Vehicle:
    """Plant data: FMU parameter values by name, and what the TCU needs to know of them."""

    path: Path
    parameters: dict[str, float]
    description: str = ""

    def __getitem__(self, name: str) -> float:
        return self.parameters[name]


def load_vehicle(path: Path | str, overrides: dict[str, Any] | None = None) -> Vehicle:
    """Read a vehicle data file: [vehicle] name/description and [plant] FMU parameters."""
    path = Path(path).resolve()
    root = _Table(_read_toml(path), path)
    meta = root.get("vehicle", "table")
    description = meta.get("description", "string", default="")
    meta.get("name", "string")
    meta.finish()
    plant = root.get("plant", "table", expected="a table of FMU parameter values")
    parameters: dict[str, float] = {}
    for name in plant.data:
        parameters.update(_plant_values(plant, name))
    plant.finish()
    root.finish()
    for key, value in (overrides or {}).items():
        _vehicle_override(parameters, key, value, path)
    for required in ("i1", "i2", "i3", "i4", "i5", "i6", "iR", "ia1", "ia2", "vehicle.r_tire"):
        if required not in parameters:
            raise plant.error(required, "a number", missing=True)
    return Vehicle(path, parameters, description)


def _plant_values(plant: _Table, name: str) -> dict[str, float]:
    """One [plant] entry as FMU parameter values: a number, or an array parameter given as a
    list ('engine.fullLoad.knots' -> 'engine.fullLoad.knots[1]', ...) or a matrix as a list
    of rows ('engine.map.values[i,j]'), with Modelica's 1-based indices."""
    value = plant.data[name]
    expected = "a number, a list of numbers (array) or a list of equal-length lists of numbers (matrix)"
    if not isinstance(value, list):
        return {name: plant.get(name, "number", expected=expected)}
    if value and all(isinstance(row, list) for row in value):
        plant.used.add(name)
        if len({len(row) for row in value}) != 1 or not all(_finite_number(v) for row in value for v in row):
            raise plant.error(name, expected, value)
        return {f"{name}[{i},{j}]": float(v) for i, row in enumerate(value, 1) for j, v in enumerate(row, 1)}
    values = plant.get(name, "numbers", expected=expected)
    return {f"{name}[{i}]": v for i, v in enumerate(values, 1)}


def _vehicle_override(parameters: dict[str, float], key: str, value: Any, path: Path) -> None:
    """Vehicle overrides name FMU parameters, whose names hold dots and indices:
    'plant.vehicle.m', 'plant.engine.fullLoad.values[5]'."""
    table, _, name = key.partition(".")
    if table != "plant" or name not in parameters:
        raise ScenarioError(f"{path}: no value at '{key}' to vary (expected plant.<FMU parameter>)")
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ScenarioError(f"{path}: '{key}' is a number, cannot set it to {value!r}")
    parameters[name] = float(value)


def _gear_table(table: _Table, name: str, throttle: list[float]) -> dict[int, Table1D]:
    sub = table.get(name, "table")
    result = {}
    for key in sub.data:
        if not key.isdigit() or not 1 <= int(key) <= 6:
            raise sub.error(key, "a gear number 1..6 as key", key)
        values = sub.get(key, "numbers", check=lambda v: len(v) == len(throttle),
                         expected=f"{len(throttle)} speeds in km/h (one per schedule throttle)")
        result[int(key)] = Table1D(throttle, values, name=f"{name}.{key}")
    sub.finish()
    return result


def _curve(table: _Table, name: str) -> Table1D:
    pairs = table.get(name, "pairs", expected="a list of [time_s, value] pairs")
    times, values = zip(*pairs, strict=True)
    return Table1D(times, values, name=name)


def _check_hysteresis(schedule: _Table, lines: Schedule) -> None:
    """The downshift from gear g+1 must come at a lower speed than the upshift from g into it,
    at every throttle: otherwise the schedule hunts between the two."""
    for gear, up in lines.upshift_kmh.items():
        down = lines.downshift_kmh.get(gear + 1)
        if down is None:
            continue
        for throttle, up_speed, down_speed in zip(lines.throttle, up.y, down.y, strict=True):
            if not down_speed < up_speed:
                raise schedule.error(f"downshift_kmh.{gear + 1}", f"speeds below upshift_kmh.{gear} (the "
                                     f"{gear}-{gear + 1} upshift at {up_speed} km/h, throttle {throttle}: "
                                     "a schedule without hysteresis hunts)", down_speed)


def _gains(table: _Table, name: str) -> dict:
    sub = table.get(name, "table")
    result = {k: sub.get(k, "number", check=lambda v: v >= 0, expected="number >= 0 (a gain)")
              for k in ("kp", "ki", "kd")}
    result["derivative_filter_s"] = sub.get("derivative_filter_s", "number", default=0.01, check=_positive)
    sub.finish()
    return result


def _rpm(table: _Table, name: str, low: float = 0.0, high: float = 20000.0) -> float:
    return table.get(name, "number", check=_in(low, high), expected=f"an engine speed in rpm, {low:g}..{high:g}") * RPM


def _shift_type(root: _Table, kind: str) -> tuple[ShiftType, _Table]:
    """One [<shift type>] table: the torque-phase tables where the torque phase comes first,
    a handover time where it follows the inertia phase."""
    table = root.get(kind, "table")
    torque_first = SEQUENCES[kind][0] == "torque_phase"
    shift = ShiftType(
        inertia_s=table.get("inertia_phase_design_s", "number", check=_in(0.05, 2.0),
                            expected="a designed inertia phase in s, 0.05..2"),
        speed_pid=_gains(table, "speed_pid"),
        speed_margin=table.get("speed_margin", "number", check=_in(0.0, 0.2), expected="a fraction 0..0.2"),
        torque_reduction=table.get("torque_reduction", "number", default=0.0, check=_in(0.0, 0.9),
                                   expected="a share of the engine torque, 0..0.9"),
        engine_assist=table.get("engine_assist", "number", default=0.0, check=_in(0.0, 1.0),
                                expected="a share of the inertia torque, 0..1"),
        engine_assist_lead_s=table.get("engine_assist_lead_s", "number", default=0.0, check=_in(0.0, 0.5),
                                       expected="a lead time in s, 0..0.5"),
        min_drive_share=table.get("min_drive_share", "number", default=0.0, check=_in(0.0, 0.9),
                                  expected="a share of the engine torque, 0..0.9"),
    )
    if torque_first:
        shift.off_going_torque = _curve(table, "off_going_torque_ratio")
        shift.on_coming_torque = _curve(table, "on_coming_torque_ratio")
        shift.torque_phase_timeout_s = table.get("torque_phase_timeout_s", "number", check=_in(0.01, 2.0))
    else:
        shift.handover_s = table.get("handover_s", "number", check=_in(0.01, 1.0),
                                     expected="a handover time in s, 0.01..1")
    return shift, table


def _pedal_map(vehicle: Vehicle) -> Table1D | None:
    """The engine's pedal map as the engine controller knows it: the fraction of the way from drag
    to full-load torque against the pedal, averaged over the map's speeds (None without a map)."""
    knots = [v for k, v in sorted(vehicle.parameters.items(), key=lambda item: item[0])
             if k.startswith("engine.partLoad.knots_2[")]
    prefix = "engine.partLoad.values["
    cells = {tuple(int(i) for i in k[len(prefix):-1].split(",")): v for k, v in vehicle.parameters.items()
             if k.startswith(prefix)}
    if not knots or not cells:
        return None
    rows = sorted({i for i, _ in cells})
    columns = sorted({j for _, j in cells})
    fractions = [sum(cells[(i, j)] for i in rows) / len(rows) for j in columns]
    return Table1D(sorted(knots), fractions, name="engine.partLoad")


def _full_load(vehicle: Vehicle) -> Table1D:
    """The engine's full-load curve from the vehicle data (the torque limit an ECU reports)."""
    def array(name: str) -> list[float]:
        prefix = f"engine.fullLoad.{name}["
        values = {int(k[len(prefix):-1]): v for k, v in vehicle.parameters.items() if k.startswith(prefix)}
        return [values[i] for i in sorted(values)]

    knots, values = array("knots"), array("values")
    if not knots or len(knots) != len(values):
        raise ScenarioError(f"{vehicle.path}: key 'plant.engine.fullLoad.knots': expected the engine's full-load "
                            "curve (equal-length knots and values), found nothing")
    return Table1D(knots, values, name="engine.fullLoad")


def load_calibration(path: Path | str, vehicle: Vehicle, overrides: dict[str, Any] | None = None) -> Calibration:
    """Read a calibration file (PID gains, tables, schedule) for a vehicle."""
    path = Path(path).resolve()
    root = _Table(_read_toml(path, overrides), path)
    tables = {name: root.get(name, "table") for name in ("clutch", "drive_off", "launch", "creep", "hill_hold",
                                                          "synchronizer", "shift", "schedule")}
    clutch, drive_off, launch, creep = tables["clutch"], tables["drive_off"], tables["launch"], tables["creep"]
    hill, sync, shift, schedule = tables["hill_hold"], tables["synchronizer"], tables["shift"], tables["schedule"]
    throttle = schedule.get("throttle", "numbers", check=lambda v: all(0 <= x <= 1 for x in v)
                            and all(b > a for a, b in zip(v, v[1:], strict=False)),
                            expected="increasing throttle values in 0..1")
    launch_speed = _curve(launch, "engine_speed_rpm")
    launch_speed = Table1D(launch_speed.x, launch_speed.y * RPM, name="launch.engine_speed_rpm")
    gear_ratios = {1: vehicle["i1"], 2: vehicle["i2"], 3: vehicle["i3"], 4: vehicle["i4"], 5: vehicle["i5"],
                   6: vehicle["i6"], -1: -vehicle["iR"]}
    final_drive = {g: vehicle["ia2"] if g in (3, 4) else vehicle["ia1"] for g in gear_ratios}
    shift_types = {}
    for kind in SEQUENCES:
        shift_types[kind], tables[kind] = _shift_type(root, kind)
    lines = Schedule(
        throttle=throttle,
        upshift_kmh=_gear_table(schedule, "upshift_kmh", throttle),
        downshift_kmh=_gear_table(schedule, "downshift_kmh", throttle),
        min_gear_time_s=schedule.get("min_gear_time_s", "number", check=_in(0.0, 10.0)),
        kickdown_throttle=schedule.get("kickdown_throttle", "number", check=_in(0.0, 1.0)),
        kickdown_max_speed=_rpm(schedule, "kickdown_max_rpm", 1000.0),
        kickdown_max_s=schedule.get("kickdown_max_s", "number", default=1.0, check=_in(0.1, 5.0)),
        pedal_settle_rate=schedule.get("pedal_settle_per_s", "number", check=_positive),
        upshift_speed=_rpm(schedule, "upshift_rpm", 1000.0),
        max_downshift_speed=_rpm(schedule, "max_downshift_rpm", 1000.0),
        over_speed=_rpm(schedule, "over_speed_rpm", 1000.0),
        min_drive_speed=_rpm(schedule, "min_drive_rpm"),
        reserve_acceleration=schedule.get("reserve_acceleration_mps2", "number", check=_in(-5.0, 5.0)),
        preselect_hold_s=schedule.get("preselect_hold_s", "number", check=_in(0.0, 10.0)),
        preselect_max_speed=_rpm(schedule, "preselect_max_rpm", 1000.0),
        preselect_acceleration=schedule.get("preselect_acceleration_mps2", "number", check=_in(0.0, 5.0)),
    )
    for gear in range(1, 6):
        if gear not in lines.upshift_kmh:
            raise schedule.error(f"upshift_kmh.{gear}", "a line for every gear 1..5", missing=True)
    for gear in range(2, 7):
        if gear not in lines.downshift_kmh:
            raise schedule.error(f"downshift_kmh.{gear}", "a line for every gear 2..6", missing=True)
    _check_hysteresis(schedule, lines)
    calibration = Calibration(
        gear_ratios=gear_ratios,
        final_drive=final_drive,
        tire_radius=vehicle["vehicle.r_tire"],
        engine_inertia=vehicle.parameters.get("Ie", 0.2) + vehicle.parameters.get("I1", 0.06),
        engine_full_load=_full_load(vehicle),
        pedal_map=_pedal_map(vehicle),
        clutch=ClutchLimits(
            max_capacity=clutch.get("max_capacity_Nm", "number", check=_positive),
            clamp_margin=clutch.get("clamp_margin", "number", check=_in(1.0, 5.0)),
            clamp_offset=clutch.get("clamp_offset_Nm", "number", check=_in(0.0, 1000.0)),
            clamp_rate=clutch.get("clamp_rate_Nm_per_s", "number", check=_positive),
            lock_slip=clutch.get("lock_slip_rad_s", "number", check=_positive),
            lock_hold_s=clutch.get("lock_hold_s", "number", check=_in(0.0, 1.0)),
            slip_detect=clutch.get("slip_detect_rad_s", "number", check=_positive)),
        drive_off=DriveOff(
            launch_throttle=drive_off.get("launch_throttle", "number", check=_in(0.0, 0.5)),
            standstill_kmh=drive_off.get("standstill_kmh", "number", check=_in(0.0, 5.0)),
            brake_hold=drive_off.get("brake_hold_Nm", "number", check=_positive),
            declutch_speed=_rpm(drive_off, "declutch_rpm"),
            vehicle_mass=drive_off.get("vehicle_mass_kg", "number", check=_positive),
            launch_pid=_gains(launch, "pid"),
            launch_max=launch.get("max_capacity_Nm", "number", check=_positive),
            launch_feed_forward=launch.get("feed_forward_ratio", "number", check=_in(0.0, 2.0)),
            launch_rate=launch.get("take_up_rate_Nm_per_s", "number", check=_positive),
            launch_speed=launch_speed,
            lockup_slip=_rpm(launch, "lockup_slip_rpm"),
            lockup_s=launch.get("lockup_s", "number", check=_positive),
            anti_stall_speed=_rpm(launch, "anti_stall_rpm", 200.0),
            creep_pid=_gains(creep, "pid"),
            creep_max=creep.get("max_capacity_Nm", "number", check=_positive),
            creep_speed_kmh=creep.get("target_speed_kmh", "number", check=_in(0.5, 20.0)),
            creep_ramp_s=creep.get("target_ramp_s", "number", check=_positive),
            hill_hold_grade=hill.get("min_grade", "number", check=_in(0.0, 1.0)),
            hill_hold_s=hill.get("hold_s", "number", check=_in(0.0, 30.0)),
            hill_hold_release_s=hill.get("release_s", "number", check=_positive)),
        sync=Synchronizer(settle_s=sync.get("settle_s", "number", check=_in(0.0, 2.0)),
                          slip=sync.get("slip_rad_s", "number", check=_positive),
                          after_shift_s=sync.get("after_shift_s", "number", default=0.0, check=_in(0.0, 2.0))),
        shifts=shift_types,
        schedule=lines,
        power_on_torque=shift.get("power_on_torque_Nm", "number", check=_in(0.0, 200.0)),
        shift_time_limit_s=shift.get("time_limit_s", "number", check=_in(0.1, 10.0)),
        torque_restore_rate=shift.get("torque_restore_Nm_per_s", "number", check=_positive),
        jerk_target=shift.get("jerk_target_mps3", "number", check=_in(0.5, 100.0)),
    )
    limits = root.get("limits", "table", default=None)
    if limits is not None:
        tables["limits"] = limits
        calibration.limits = Limits(
            facing_temperature=limits.get("facing_temperature_C", "number", check=_in(50.0, 1000.0)) + 273.15,
            engagement_energy_J=limits.get("engagement_energy_kJ", "number", check=_positive) * 1e3,
            tie_up_Nm=limits.get("tie_up_Nm", "number", check=_positive))
    engine_control = root.get("engine_control", "table", default=None)
    if engine_control is not None:
        tables["engine_control"] = engine_control
        calibration.driveability = Driveability(
            jerk_target=engine_control.get("jerk_target_mps3", "number", check=_in(0.5, 100.0)),
            lag_s=engine_control.get("lag_s", "number", check=_in(0.0, 2.0)),
            anti_jerk_gain=engine_control.get("anti_jerk_Nm_per_rad_s", "number", check=_in(0.0, 100.0)),
            anti_jerk_limit=engine_control.get("anti_jerk_limit_Nm", "number", check=_in(0.0, 500.0)))
    for table in (*tables.values(), root):
        table.finish()
    return calibration


@dataclass
class Scenario:
    """A validated scenario with its vehicle and calibration."""

    path: Path
    name: str
    description: str
    vehicle: Vehicle
    calibration: Calibration
    calibration_path: Path
    duration_s: float
    step_s: float
    mode: str
    schedule: bool
    throttle: list[tuple[float, float]]
    grade: list[tuple[float, float]]
    extra_mass_kg: float
    start_gear: int
    start_speed_kmh: float
    forced_shifts: list[tuple[float, int]] = field(default_factory=list)
    plant_overrides: dict[str, float] = field(default_factory=dict)
    brake: list[tuple[float, float]] = field(default_factory=lambda: [(0.0, 0.0)])
    cycle: Cycle | None = None               # a speed trace the driver follows
    follower: FollowerGains | None = None    # how that driver drives
    record_step_s: float = 0.0               # outputs are kept every this long (0: every step)

    @property
    def parameters(self) -> dict[str, float]:
        """FMU parameter values for this run: vehicle data, then scenario overrides."""
        values = dict(self.vehicle.parameters)
        values["vehicle.m_extra"] = self.extra_mass_kg
        values.update(self.plant_overrides)
        return values


CYCLE_RECORD_STEP = 0.01  # s: a drive cycle keeps its outputs every 10 ms (an hour stays in memory)


def _follower(driver: _Table) -> FollowerGains:
    """The [driver.follower] table: the speed-following driver's gains (all optional)."""
    table = driver.get("follower", "table", default=None)
    gains = FollowerGains()
    if table is None:
        return gains
    for key in vars(gains):
        setattr(gains, key, table.get(key, "number", default=getattr(gains, key), check=lambda v: v >= 0,
                                      expected="a number >= 0"))
    table.finish()
    return gains


def split_overrides(overrides: dict[str, Any] | None) -> dict[str, dict[str, Any]]:
    """{'calibration.launch.pid.kp': 0.2, ...} -> {'calibration': {'launch.pid.kp': 0.2}, ...}."""
    result: dict[str, dict[str, Any]] = {"scenario": {}, "vehicle": {}, "calibration": {}}
    for key, value in (overrides or {}).items():
        target, _, rest = key.partition(".")
        if target not in result or not rest:
            raise ScenarioError(f"parameter '{key}': expected a path starting with scenario., vehicle. or "
                                f"calibration. (e.g. calibration.launch.pid.kp)")
        result[target][rest] = value
    return result


def load_scenario(path: Path | str = DEFAULT_SCENARIO, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file, its vehicle and its calibration.

    `overrides` replaces values by dotted path before validation, e.g.
    {'calibration.power_on_upshift.inertia_phase_design_s': 0.7, 'vehicle.plant.vehicle.m': 1500.0,
    'scenario.road.extra_mass_kg': 200.0, 'calibration.power_on_upshift.on_coming_torque_ratio[1][0]': 0.3}.
    """
    path = Path(path).resolve()
    parts = split_overrides(overrides)
    root = _Table(_read_toml(path, parts["scenario"]), path)
    name = root.get("name", "string")
    description = root.get("description", "string", default="")
    vehicle_path = root.file("vehicle")
    calibration_path = root.file("calibration")
    driver = root.get("driver", "table")
    cycle, follower = None, None
    if "cycle" in driver.data:
        # a driver who follows a speed trace instead of pedal tables
        try:
            cycle = load_cycle(driver.get("cycle", "string", expected="a bundled cycle name or a .csv file"),
                               relative_to=path.parent)
        except CycleError as bad:
            raise driver.error("cycle", "a bundled cycle name or a readable cycle .csv file", str(bad)) from bad
        follower = _follower(driver)
    duration = root.get("duration_s", "number", default=cycle.duration_s if cycle else ..., check=_in(1e-3, 3600.0),
                        expected="a duration in s (0, 3600]")
    step = root.get("step_s", "number", default=1e-3, check=lambda v: 1e-5 <= v <= min(0.1, duration),
                    expected=f"a step in s [1e-5, {min(0.1, duration)}] (at most the duration)")
    record = root.get("record_step_s", "number", default=CYCLE_RECORD_STEP if cycle else step,
                      check=lambda v: step <= v <= min(1.0, duration) and abs(v / step - round(v / step)) < 1e-9,
                      expected=f"a whole multiple of the step {step} s, at most {min(1.0, duration):g} s "
                               f"(1 s and the duration)")
    mode = root.get("mode", "string", default="drive", check=lambda v: v in ("drive", "creep"),
                    expected="'drive' or 'creep'")
    schedule = root.get("schedule", "boolean", default=True)
    throttle = driver.get("throttle", "pairs", default=[(0.0, 0.0)] if cycle else ...,
                          expected="a list of [time_s, throttle] pairs")
    for _time, value in throttle:
        if not 0.0 <= value <= 1.0:
            raise driver.error("throttle", "throttle values in 0..1", value)
    brake = driver.get("brake", "pairs", default=[(0.0, 0.0)], expected="a list of [time_s, brake torque N.m] pairs")
    for _time, value in brake:
        if not 0.0 <= value <= 10000.0:
            raise driver.error("brake", "brake torques at the wheels in 0..10000 N.m", value)
    if cycle is not None and ("throttle" in driver.data or "brake" in driver.data):
        raise driver.error("cycle", "either a cycle or throttle and brake tables, not both", "both")
    driver.finish()
    road = root.get("road", "table", default=None)
    grade = [(0.0, 0.0)]
    extra_mass = 0.0
    if road is not None:
        grade = road.get("grade", "pairs", default=grade, expected="a list of [time_s, grade] pairs")
        for _time, value in grade:
            if not -0.5 <= value <= 0.5:
                raise road.error("grade", "grades (rise over run) in -0.5..0.5", value)
        extra_mass = road.get("extra_mass_kg", "number", default=0.0, check=_in(0.0, 5000.0),
                              expected="an extra mass in kg, 0..5000")
        road.finish()
    start = root.get("start", "table", default=None)
    start_gear, start_speed = 1, 0.0
    if start is not None:
        start_gear = start.get("gear", "integer", default=1, check=lambda v: v == -1 or 1 <= v <= 6,
                               expected="a gear 1..6, or -1 for reverse")
        start_speed = start.get("vehicle_speed_kmh", "number", default=0.0, check=_in(0.0, 250.0),
                                expected="a speed in km/h, 0..250")
        start.finish()
    shifts: list[tuple[float, int]] = []
    if "shift" in root.data:
        root.used.add("shift")
        entries = root.data["shift"]
        if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
            raise root.error("shift", "an array of tables [[shift]]", entries)
        for index, entry in enumerate(entries):
            item = _Table(entry, path, f"shift[{index}].")
            time_s = item.get("time_s", "number", check=lambda v: 0.0 <= v < duration,
                              expected=f"a time in [0, {duration}) s (a shift at the end never happens)")
            to_gear = item.get("to_gear", "integer", check=lambda v: 1 <= v <= 6, expected="a gear 1..6")
            item.finish()
            previous_gear = shifts[-1][1] if shifts else None
            previous_time = shifts[-1][0] if shifts else -1.0
            if time_s <= previous_time:
                raise item.error("time_s", f"a time after the previous shift's {previous_time} s", time_s)
            if to_gear == previous_gear:
                raise item.error("to_gear", f"a gear other than the previous request's {previous_gear}", to_gear)
            shifts.append((time_s, to_gear))
    plant = root.get("plant", "table", default=None)
    overrides = {}
    if plant is not None:
        for key in plant.data:
            overrides.update(_plant_values(plant, key))
        plant.finish()
    root.finish()
    if shifts and start_gear < 1:
        raise ScenarioError(f"{path}: key 'shift': a run in reverse (start gear -1) takes no shift requests")

    vehicle = load_vehicle(vehicle_path, parts["vehicle"])
    calibration = load_calibration(calibration_path, vehicle, parts["calibration"])
    limit = vehicle.parameters.get("engine.w_limit")
    ratio = abs(calibration.overall_ratio(start_gear))
    if start_speed > 0.0 and limit is not None and ratio > 0.0:  # a start the engine could not be turning at
        fastest = limit * calibration.tire_radius / ratio / KMH
        if start_speed > fastest:
            raise ScenarioError(f"{path}: key 'start.vehicle_speed_kmh': expected a speed the start gear "
                                f"{start_gear} can be driven at (at most {fastest:.0f} km/h: the engine's rev "
                                f"limit), found {start_speed:g}")
    return Scenario(path, name, description, vehicle, calibration, calibration_path, duration, step, mode,
                    schedule, throttle, grade, extra_mass, start_gear, start_speed, shifts, overrides, brake,
                    cycle, follower, record)
