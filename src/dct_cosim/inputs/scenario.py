"""Scenario files (TOML), validated up front with the vehicle and calibration files they name
(vehicle.py, calibration_file.py).

Every problem is reported as one ScenarioError that names the file, the key, what was
expected and what was found. Paths inside a file are relative to that file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dct_cosim.control.calibration import Calibration
from dct_cosim.control.driver import FollowerGains
from dct_cosim.files import ScenarioError, Table, in_range, read_with_overrides
from dct_cosim.gearbox import MAX_FORWARD_GEARS
from dct_cosim.inputs.calibration_file import load_calibration
from dct_cosim.inputs.cycles import KMH, Cycle, CycleError, load_cycle
from dct_cosim.inputs.vehicle import Vehicle, load_vehicle, plant_values
from dct_cosim.internals import ENGINE_START_TEMPERATURE
from dct_cosim.resources import SCENARIO_DIR

DEFAULT_SCENARIO = SCENARIO_DIR / "upshift_1_2.toml"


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


def _follower(driver: Table) -> FollowerGains:
    """The [driver.follower] table: the speed-following driver's gains (all optional)."""
    table = driver.get("follower", "table", default=None, expected="a table of the speed follower's gains")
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


def scenario_path(given: Path | str) -> Path:
    """The scenario file a user names: a path to a .toml file, or the name of a bundled scenario
    as `dct-cosim scenarios` lists it, without `.toml` (`launch`, `battery/kickdown_6_3`). A path
    that ends in .toml is always a path, never looked up among the bundled ones."""
    path = Path(given)
    if path.suffix == "" and not path.exists():
        bundled = SCENARIO_DIR / f"{given}.toml"
        if bundled.is_file():
            return bundled
        raise ScenarioError(f"{given}: no such file, nor a bundled scenario of that name "
                            "(dct-cosim scenarios lists them; a file's path ends in .toml)")
    return path.resolve()


def load_scenario(path: Path | str = DEFAULT_SCENARIO, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file, its vehicle and its calibration; `path` as
    `scenario_path` takes it (a file, or a bundled scenario's name).

    `overrides` replaces values by dotted path before validation, e.g.
    `{'calibration.power_on_upshift.inertia_phase_design_s': 0.7, 'vehicle.plant.vehicle.m': 1500.0,
    'scenario.road.extra_mass_kg': 200.0, 'calibration.power_on_upshift.on_coming_torque_ratio[1][0]': 0.3}`.
    """
    path = scenario_path(path)
    parts = split_overrides(overrides)
    root = Table(read_with_overrides(path, parts["scenario"]), path)
    name = root.get("name", "string", expected="a string: the scenario's name (the default result folder)")
    description = root.get("description", "string", default="", expected="a string describing the scenario")
    vehicle_path = root.file("vehicle")
    calibration_path = root.file("calibration")
    driver = root.get("driver", "table", expected="a table: the pedals over time, or a drive cycle")
    cycle, follower = None, None
    if "cycle" in driver.data:
        # a driver who follows a speed trace instead of pedal tables
        try:
            cycle = load_cycle(driver.get("cycle", "string", expected="a bundled cycle name or a .csv file"),
                               relative_to=path.parent)
        except CycleError as bad:
            raise driver.error("cycle", "a bundled cycle name or a readable cycle .csv file", str(bad)) from bad
        follower = _follower(driver)
    duration = root.get("duration_s", "number", default=cycle.duration_s if cycle else ...,
                        check=in_range(1e-3, 3600.0), expected="a duration in s (0, 3600]")
    step = root.get("step_s", "number", default=1e-3, check=lambda v: 1e-5 <= v <= min(0.1, duration),
                    expected=f"a step in s [1e-5, {min(0.1, duration)}] (at most the duration)")
    record = root.get("record_step_s", "number", default=CYCLE_RECORD_STEP if cycle else step,
                      check=lambda v: step <= v <= min(1.0, duration) and abs(v / step - round(v / step)) < 1e-9,
                      expected=f"a whole multiple of the step {step} s, at most {min(1.0, duration):g} s "
                               f"(1 s and the duration)")
    mode = root.get("mode", "string", default="drive", check=lambda v: v in ("drive", "creep"),
                    expected="'drive' or 'creep'")
    schedule = root.get("schedule", "boolean", default=True,
                        expected="true or false: the TCU shifts on its schedule (false: only the [[shift]] requests)")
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
    road = root.get("road", "table", default=None, expected="a table: the grade and an extra mass")
    grade = [(0.0, 0.0)]
    extra_mass = 0.0
    if road is not None:
        grade = road.get("grade", "pairs", default=grade, expected="a list of [time_s, grade] pairs")
        for _time, value in grade:
            if not -0.5 <= value <= 0.5:
                raise road.error("grade", "grades (rise over run) in -0.5..0.5", value)
        extra_mass = road.get("extra_mass_kg", "number", default=0.0, check=in_range(0.0, 5000.0),
                              expected="an extra mass in kg, 0..5000")
        road.finish()
    start = root.get("start", "table", default=None, expected="a table: a start moving in gear, an engine's "
                                                                "start temperature")
    start_gear, start_speed, engine_start_C = 1, 0.0, None
    if start is not None:
        start_gear = start.get("gear", "integer", default=1, check=lambda v: v == -1 or 1 <= v <= MAX_FORWARD_GEARS,
                               expected=f"a gear 1..{MAX_FORWARD_GEARS}, or -1 for reverse")
        start_speed = start.get("vehicle_speed_kmh", "number", default=0.0, check=in_range(0.0, 250.0),
                                expected="a speed in km/h, 0..250")
        engine_start_C = start.get("engine_temperature_C", "number", default=None, check=in_range(-40.0, 120.0),
                                   expected="the engine's coolant and oil temperature at the start, degC -40..120 "
                                            "(a cold start: the soak's temperature; default a warm engine, 90)")
        start.finish()
    shifts: list[tuple[float, int]] = []
    for item in root.get("shift", "tables", default=[], expected="an array of tables [[shift]]: a request for a "
                                                                  "gear at a time (the schedule's requests beside)"):
        time_s = item.get("time_s", "number", check=lambda v: 0.0 <= v < duration,
                          expected=f"a time in [0, {duration}) s (a shift at the end never happens)")
        to_gear = item.get("to_gear", "integer", check=lambda v: 1 <= v <= MAX_FORWARD_GEARS,
                           expected=f"a gear 1..{MAX_FORWARD_GEARS}")
        item.finish()
        previous_gear = shifts[-1][1] if shifts else None
        previous_time = shifts[-1][0] if shifts else -1.0
        if time_s <= previous_time:
            raise item.error("time_s", f"a time after the previous shift's {previous_time} s", time_s)
        if to_gear == previous_gear:
            raise item.error("to_gear", f"a gear other than the previous request's {previous_gear}", to_gear)
        shifts.append((time_s, to_gear))
    plant = root.get("plant", "table", default=None, expected="a table of FMU parameter values over the vehicle's")
    overrides = {}
    if plant is not None:
        for key in plant.data:
            overrides.update(plant_values(plant, key))
        plant.finish()
    if engine_start_C is not None:
        if ENGINE_START_TEMPERATURE in overrides:
            raise plant.error(ENGINE_START_TEMPERATURE, "nothing: start.engine_temperature_C sets it",
                              overrides[ENGINE_START_TEMPERATURE])
        overrides[ENGINE_START_TEMPERATURE] = engine_start_C + 273.15
    root.finish()
    if shifts and start_gear < 1:
        raise ScenarioError(f"{path}: key 'shift': a run in reverse (start gear -1) takes no shift requests")

    vehicle = load_vehicle(vehicle_path, parts["vehicle"])
    top = vehicle.gearbox.top_gear
    if start_gear > top or any(gear > top for _, gear in shifts):
        key = "start.gear" if start_gear > top else "shift.to_gear"
        raise ScenarioError(f"{path}: key '{key}': expected a gear of the vehicle's {vehicle.gearbox.model} "
                            f"(1..{top}), found {start_gear if start_gear > top else max(g for _, g in shifts)}")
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
