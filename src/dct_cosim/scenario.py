"""Scenario, vehicle and calibration files (TOML), validated up front.

Every problem is reported as one ScenarioError that names the file, the key, what was
expected and what was found. Paths inside a file are relative to that file.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dct_cosim.control.tables import Table1D
from dct_cosim.control.tcu import Calibration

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
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as bad:
        raise error(f"{path}: not valid TOML: {bad}") from bad


def _read_toml(path: Path, overrides: dict[str, Any] | None = None) -> dict:
    data = read_toml_file(path)
    for key, value in (overrides or {}).items():
        set_path(data, key, value, path)
    return data


_PATH_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def split_path(key: str) -> list[str | int]:
    """'upshift.off_going_torque_ratio[2][0]' -> ['upshift', 'off_going_torque_ratio', 2, 0]."""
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


def _check_hysteresis(schedule: _Table, calibration: Calibration) -> None:
    """The downshift from gear g+1 must come at a lower speed than the upshift from g into it,
    at every throttle: otherwise the schedule hunts between the two."""
    for gear, up in calibration.upshift_kmh.items():
        down = calibration.downshift_kmh.get(gear + 1)
        if down is None:
            continue
        for throttle, up_speed, down_speed in zip(calibration.schedule_throttle, up.y, down.y, strict=True):
            if not down_speed < up_speed:
                raise schedule.error(f"downshift_kmh.{gear + 1}", f"speeds below upshift_kmh.{gear} (the "
                                     f"{gear}-{gear + 1} upshift at {up_speed} km/h, throttle {throttle}: "
                                     "a schedule without hysteresis hunts)", down_speed)


def load_calibration(path: Path | str, vehicle: Vehicle, overrides: dict[str, Any] | None = None) -> Calibration:
    """Read a calibration file (PID gains, tables, schedule) for a vehicle."""
    path = Path(path).resolve()
    root = _Table(_read_toml(path, overrides), path)
    clutch = root.get("clutch", "table")
    launch = root.get("launch", "table")
    creep = root.get("creep", "table")
    sync = root.get("synchronizer", "table")
    up = root.get("upshift", "table")
    down = root.get("downshift", "table")
    schedule = root.get("schedule", "table")

    def gains(table: _Table, name: str) -> dict:
        sub = table.get(name, "table")
        result = {k: sub.get(k, "number", check=lambda v: v >= 0, expected="number >= 0 (a gain)")
                  for k in ("kp", "ki", "kd")}
        result["derivative_filter_s"] = sub.get("derivative_filter_s", "number", default=0.01, check=_positive)
        sub.finish()
        return result

    throttle = schedule.get("throttle", "numbers", check=lambda v: all(0 <= x <= 1 for x in v)
                            and all(b > a for a, b in zip(v, v[1:], strict=False)),
                            expected="increasing throttle values in 0..1")
    gear_ratios = {1: vehicle["i1"], 2: vehicle["i2"], 3: vehicle["i3"], 4: vehicle["i4"], 5: vehicle["i5"],
                   6: vehicle["i6"], -1: -vehicle["iR"]}
    final_drive = {g: vehicle["ia2"] if g in (3, 4) else vehicle["ia1"] for g in gear_ratios}
    calibration = Calibration(
        gear_ratios=gear_ratios,
        final_drive=final_drive,
        tire_radius=vehicle["vehicle.r_tire"],
        clutch_max=clutch.get("max_capacity_Nm", "number", check=_positive),
        clamp_margin=clutch.get("clamp_margin", "number", check=_in(1.0, 5.0)),
        clamp_offset=clutch.get("clamp_offset_Nm", "number", check=_in(0.0, 1000.0)),
        clamp_rate=clutch.get("clamp_rate_Nm_per_s", "number", check=_positive),
        lock_slip=clutch.get("lock_slip_rad_s", "number", check=_positive),
        lock_hold_s=clutch.get("lock_hold_s", "number", check=_in(0.0, 1.0)),
        slip_detect=clutch.get("slip_detect_rad_s", "number", check=_positive),
        launch_pid=gains(launch, "pid"),
        launch_max=launch.get("max_capacity_Nm", "number", check=_positive),
        creep_pid=gains(creep, "pid"),
        creep_max=creep.get("max_capacity_Nm", "number", check=_positive),
        creep_speed_kmh=creep.get("target_speed_kmh", "number", check=_in(0.5, 20.0)),
        creep_ramp_s=creep.get("target_ramp_s", "number", check=_positive),
        sync_settle_s=sync.get("settle_s", "number", check=_in(0.0, 2.0)),
        sync_slip=sync.get("slip_rad_s", "number", check=_positive),
        up_off_torque=_curve(up, "off_going_torque_ratio"),
        up_on_torque=_curve(up, "on_coming_torque_ratio"),
        up_torque_timeout_s=up.get("torque_phase_timeout_s", "number", check=_positive),
        up_off_release_s=up.get("off_going_release_s", "number", check=_positive),
        up_inertia_time_s=up.get("inertia_phase_design_s", "number", check=_positive),
        up_on_feed_forward=up.get("on_coming_feed_forward_ratio", "number", check=_in(0.0, 5.0)),
        up_inertia_feed_forward=up.get("inertia_feed_forward_kgm2", "number", check=_in(0.0, 5.0),
                                       expected="the engine-side inertia in kg.m2 (0..5)"),
        up_pull_through=up.get("ratio_pull_through", "number", check=_in(0.0, 0.2),
                               expected="a fraction of the new ratio, 0..0.2"),
        up_pid=gains(up, "ratio_pid"),
        down_off_torque=_curve(down, "off_going_torque_ratio"),
        down_on_torque=_curve(down, "on_coming_torque_ratio"),
        down_trigger_ratio=down.get("torque_phase_trigger_ratio", "number", check=_in(0.9, 1.2)),
        down_inertia_timeout_s=down.get("inertia_phase_timeout_s", "number", check=_positive),
        down_off_release_s=down.get("off_going_release_s", "number", check=_positive),
        schedule_throttle=throttle,
        upshift_kmh=_gear_table(schedule, "upshift_kmh", throttle),
        downshift_kmh=_gear_table(schedule, "downshift_kmh", throttle),
        min_gear_time_s=schedule.get("min_gear_time_s", "number", check=_in(0.0, 10.0)),
    )
    _check_hysteresis(schedule, calibration)
    for table in (clutch, launch, creep, sync, up, down, schedule, root):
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

    @property
    def parameters(self) -> dict[str, float]:
        """FMU parameter values for this run: vehicle data, then scenario overrides."""
        values = dict(self.vehicle.parameters)
        values["vehicle.m_extra"] = self.extra_mass_kg
        values.update(self.plant_overrides)
        return values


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
    {'calibration.upshift.inertia_phase_design_s': 0.7, 'vehicle.plant.vehicle.m': 1500.0,
    'scenario.road.extra_mass_kg': 200.0, 'calibration.upshift.on_coming_torque_ratio[1][0]': 0.3}.
    """
    path = Path(path).resolve()
    parts = split_overrides(overrides)
    root = _Table(_read_toml(path, parts["scenario"]), path)
    name = root.get("name", "string")
    description = root.get("description", "string", default="")
    vehicle_path = root.file("vehicle")
    calibration_path = root.file("calibration")
    duration = root.get("duration_s", "number", check=_in(1e-3, 3600.0), expected="a duration in s (0, 3600]")
    step = root.get("step_s", "number", default=1e-3, check=lambda v: 1e-5 <= v <= min(0.1, duration),
                    expected=f"a step in s [1e-5, {min(0.1, duration)}] (at most the duration)")
    mode = root.get("mode", "string", default="drive", check=lambda v: v in ("drive", "creep"),
                    expected="'drive' or 'creep'")
    schedule = root.get("schedule", "boolean", default=True)
    driver = root.get("driver", "table")
    throttle = driver.get("throttle", "pairs", expected="a list of [time_s, throttle] pairs")
    for _time, value in throttle:
        if not 0.0 <= value <= 1.0:
            raise driver.error("throttle", "throttle values in 0..1", value)
    brake = driver.get("brake", "pairs", default=[(0.0, 0.0)], expected="a list of [time_s, brake torque N.m] pairs")
    for _time, value in brake:
        if not 0.0 <= value <= 10000.0:
            raise driver.error("brake", "brake torques at the wheels in 0..10000 N.m", value)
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
        start_gear = start.get("gear", "integer", default=1, check=lambda v: 1 <= v <= 6, expected="a gear 1..6")
        start_speed = start.get("vehicle_speed_kmh", "number", default=0.0, check=_in(0.0, 250.0),
                                expected="a speed in km/h, 0..250")
        start.finish()
    shifts = []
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
            shifts.append((time_s, to_gear))
            if previous_gear is not None and abs(to_gear - previous_gear) != 1:
                raise item.error("to_gear", f"a neighbour of gear {previous_gear} (a DCT shifts between its "
                                 "two shafts, one gear at a time)", to_gear)
    plant = root.get("plant", "table", default=None)
    overrides = {}
    if plant is not None:
        for key in plant.data:
            overrides.update(_plant_values(plant, key))
        plant.finish()
    root.finish()
    if shifts and abs(shifts[0][1] - start_gear) != 1:
        raise ScenarioError(f"{path}: key 'shift[0].to_gear': expected a neighbour of the start gear {start_gear} "
                            f"(a DCT shifts between its two shafts, one gear at a time), found {shifts[0][1]}")

    vehicle = load_vehicle(vehicle_path, parts["vehicle"])
    calibration = load_calibration(calibration_path, vehicle, parts["calibration"])
    return Scenario(path, name, description, vehicle, calibration, calibration_path, duration, step, mode,
                    schedule, throttle, grade, extra_mass, start_gear, start_speed, shifts, overrides, brake)
