"""Vehicle files: the plant's parameters ([plant], FMU parameter values by name), the car's road
load as the EPA's test car list gives it ([road_load]: test weight and target coefficients A, B, C,
or a coastdown fit F0, F1, F2), checks the file carries on its gearing ([checks]: axle ratio, N/V),
and the vehicle's name and description, validated up front. A file may base on another car and
take its own EPA record (`derived_vehicles`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dct_cosim.files import ScenarioError, Table, finite_number, in_range, positive, read_with_overrides
from dct_cosim.gearbox import DEFAULT, GEARBOXES, Gearbox
from dct_cosim.inputs.cycles import MILE
from dct_cosim.inputs.derived_vehicles import apply_epa_record, with_base
from dct_cosim.road import GRAVITY

POUND = 0.45359237            # kg
POUND_FORCE = POUND * GRAVITY  # N: a pound's weight under standard gravity (4.448 N)
MPH = MILE / 3.6              # m/s


@dataclass
class Vehicle:
    """Plant data: FMU parameter values by name, and what the TCU needs to know of them."""

    path: Path
    parameters: dict[str, float]
    description: str = ""
    measured: dict[str, float] = field(default_factory=dict)  # [measured]: the car's laboratory figures
    measured_source: str = ""
    gearbox: Gearbox = DEFAULT  # the Modelica driveline ([vehicle] driveline) and its gear layout

    def __getitem__(self, name: str) -> float:
        return self.parameters[name]

    def final_drive(self, gear: int) -> float:
        """The final drive ratio a gear reaches the output through."""
        return self.parameters[self.gearbox.final_drive_parameter(gear)]

    def gear_ratio(self, gear: int) -> float:
        """A gear's own ratio; negative for reverse (-1)."""
        return -self.parameters["iR"] if gear == -1 else self.parameters[f"i{gear}"]

    def rpm_per_mph(self, gear: int | None = None) -> float:
        """N/V: engine speed (rpm) per vehicle speed (mph) in a gear, top gear by default."""
        gear = self.gearbox.top_gear if gear is None else gear
        overall = self.gear_ratio(gear) * self.final_drive(gear)
        return overall * MPH / self.parameters["vehicle.r_tire"] * 60.0 / (2.0 * math.pi)


def load_vehicle(path: Path | str, overrides: dict[str, Any] | None = None) -> Vehicle:
    """Read a vehicle data file: [vehicle] name/description, [plant] FMU parameters, optionally
    [road_load] (converted into the FMU's vehicle parameters) and [checks] on the gearing."""
    path = Path(path).resolve()
    root = Table(apply_epa_record(with_base(read_with_overrides(path), path), path), path)
    meta = root.get("vehicle", "table", expected="a table: the vehicle's name and description")
    description = meta.get("description", "string", default="", expected="a string describing the vehicle")
    meta.get("name", "string", expected="a string: the vehicle's name")
    model = meta.get("driveline", "string", default=DEFAULT.model, check=lambda v: v in GEARBOXES,
                     expected="a Driveline class of the Modelica library: " + ", ".join(
                         f"{name} ({gearbox.description})" for name, gearbox in GEARBOXES.items()))
    meta.finish()
    gearbox = GEARBOXES[model]
    plant = root.get("plant", "table", expected="a table of FMU parameter values")
    parameters: dict[str, float] = {}
    for name in plant.data:
        parameters.update(plant_values(plant, name))
    plant.finish()
    if "road_load" in root.data:
        parameters.update(road_load_parameters(root.get("road_load", "table", expected=ROAD_LOAD_TABLE), plant,
                                               parameters))
    for key, value in (overrides or {}).items():
        _vehicle_override(parameters, key, value, path)
    for required in (*gearbox.ratio_parameters, "ia1", "ia2", "vehicle.r_tire"):
        if required not in parameters:
            raise plant.error(required, f"a number (a gear ratio of the {model}'s)", missing=True)
    vehicle = Vehicle(path, parameters, description, gearbox=gearbox)
    if "measured" in root.data:
        vehicle.measured, vehicle.measured_source = measured_figures(
            root.get("measured", "table", expected="a table of the car's measured fuel economy"))
    if "checks" in root.data:
        check_gearing(root.get("checks", "table", expected="a table of checks on the gearing"), vehicle)
    root.finish()
    return vehicle


ROAD_LOAD_TABLE = ("a table: the EPA's test weight and target coefficients (test_weight_lb, target_A_lbf, "
                   "target_B_lbf_per_mph, target_C_lbf_per_mph2) or a coastdown fit (mass_kg, F0_N, "
                   "F1_N_per_mps, F2_N_per_mps2)")
EPA_KEYS = ("test_weight_lb", "target_A_lbf", "target_B_lbf_per_mph", "target_C_lbf_per_mph2")
FIT_KEYS = ("mass_kg", "F0_N", "F1_N_per_mps", "F2_N_per_mps2")
ROAD_LOAD_TERMS = {"target_A_lbf": "the EPA target coefficient A, lbf", "target_B_lbf_per_mph": "the EPA target "
                   "coefficient B, lbf/mph", "target_C_lbf_per_mph2": "the EPA target coefficient C, lbf/mph^2",
                   "F0_N": "the coastdown fit's F0, N", "F1_N_per_mps": "the coastdown fit's F1, N/(m/s)",
                   "F2_N_per_mps2": "the coastdown fit's F2, N/(m/s)^2"}


@dataclass(frozen=True)
class RoadLoad:
    """A coastdown fit F = F0 + F1 v + F2 v^2 (N, v in m/s) at a test mass (kg)."""

    mass: float
    F0: float
    F1: float
    F2: float

    @classmethod
    def from_epa(cls, test_weight_lb: float, a_lbf: float, b_lbf_per_mph: float, c_lbf_per_mph2: float) -> RoadLoad:
        """The EPA test car list's equivalent test weight and target coefficients, in SI units."""
        return cls(test_weight_lb * POUND, a_lbf * POUND_FORCE, b_lbf_per_mph * POUND_FORCE / MPH,
                   c_lbf_per_mph2 * POUND_FORCE / MPH**2)

    def force(self, speed: float) -> float:
        """Road load (N) at a speed (m/s) on the level."""
        return self.F0 + self.F1 * speed + self.F2 * speed * speed

    def plant_parameters(self, rho_air: float, area: float) -> dict[str, float]:
        """The FMU's vehicle parameters giving this road load: f_roll = F0/(m g), f_speed = F1 and
        c_d = 2 F2/(rho A) (only c_d A matters: the frontal area the file gives is kept)."""
        return {"vehicle.m": self.mass, "vehicle.f_roll": self.F0 / (self.mass * GRAVITY),
                "vehicle.f_speed": self.F1, "vehicle.c_d": 2.0 * self.F2 / (rho_air * area)}


def road_load_parameters(table: Table, plant: Table, parameters: dict[str, float]) -> dict[str, float]:
    """[road_load]: the EPA's figures or a coastdown fit, as the FMU's vehicle parameters. The
    [plant] table then must not set the mass or the road load terms itself, and gives the air
    density and frontal area the drag coefficient is referred to."""
    given = [keys for keys in (EPA_KEYS, FIT_KEYS) if any(k in table.data for k in keys)]
    if len(given) != 1:
        raise ScenarioError(f"{table.path}: [road_load]: expected {ROAD_LOAD_TABLE[2:]}, not "
                            f"{'both' if given else 'neither'}")
    table.get("source", "string", default="", expected="a string naming where the figures come from")
    mass_key, *force_keys = given[0]
    mass = table.get(mass_key, "number", check=positive)
    forces = [table.get(key, "number", expected=ROAD_LOAD_TERMS[key]) for key in force_keys]
    table.finish()
    road = RoadLoad.from_epa(mass, *forces) if given[0] is EPA_KEYS else RoadLoad(mass, *forces)
    for name in ("vehicle.rho_air", "vehicle.area"):
        if not parameters.get(name, 0.0) > 0:
            raise plant.error(name, "a number > 0 (the drag of [road_load] is referred to it)", plant.data.get(name),
                              missing=name not in parameters)
    converted = road.plant_parameters(parameters["vehicle.rho_air"], parameters["vehicle.area"])
    for name in converted:
        if name in plant.data:
            raise plant.error(name, "nothing: [road_load] sets it", plant.data[name])
    return converted


MEASURED_TESTS = ("ftp75", "hwfet", "us06", "wltc3b", "nedc")  # the bundled cycles a car's figure can be given for


def measured_figures(table: Table) -> tuple[dict[str, float], str]:
    """[measured]: the car's unadjusted laboratory fuel economy by test (`ftp75_mpg`: the FTP's
    bag-weighted composite; `ftp75_bags_mpg`: its three bags; `hwfet_mpg`, ...) and where the
    figures come from (`source`, required): a run of that test then says how far the model is."""
    source = table.get("source", "string", check=lambda v: bool(v.strip()),
                       expected="a string naming where the figures come from")
    figures = {}
    for test in MEASURED_TESTS:
        value = table.get(f"{test}_mpg", "number", default=None, check=positive, expected="mpg (US), > 0")
        if value is not None:
            figures[f"{test}_mpg"] = value
    bags = table.get("ftp75_bags_mpg", "numbers", default=None,
                     check=lambda v: len(v) == 3 and all(x > 0 for x in v), expected="three mpg (US), > 0: bags 1-3")
    if bags is not None:
        figures.update({f"ftp75_bag{n}_mpg": value for n, value in enumerate(bags, 1)})
    table.finish()
    return figures, source


def check_gearing(table: Table, vehicle: Vehicle) -> None:
    """[checks]: the axle ratio (one of the final drives) and N/V (engine rpm per mph in top gear,
    within `n_per_v_tolerance`, 2 % by default: the EPA rounds N/V to 0.1 and the rolling radius is
    not the tyre's nominal one) the car's published data give, held against the [plant] gearing."""
    axle = table.get("axle_ratio", "number", default=None, check=positive)
    n_per_v = table.get("n_per_v_rpm_per_mph", "number", default=None, check=positive)
    tolerance = table.get("n_per_v_tolerance", "number", default=0.02, check=in_range(0.0, 0.2))
    table.finish()
    finals = (vehicle["ia1"], vehicle["ia2"])
    if axle is not None and min(abs(f - axle) for f in finals) > 0.005 * axle:
        raise table.error("axle_ratio", f"one of the final drives ia1 = {finals[0]:g}, ia2 = {finals[1]:g} "
                          "(the [plant] gearing disagrees with the car's data)", axle)
    if n_per_v is not None:
        model = vehicle.rpm_per_mph()
        if abs(model / n_per_v - 1.0) > tolerance:
            raise table.error("n_per_v_rpm_per_mph", f"the [plant] gearing's {model:.2f} rpm/mph in top gear "
                              f"within {100 * tolerance:g} % (i6, its final drive and vehicle.r_tire disagree with "
                              "the car's data)", n_per_v)


def plant_values(plant: Table, name: str) -> dict[str, float]:
    """One [plant] entry as FMU parameter values: a number, or an array parameter given as a
    list ('engine.fullLoad.knots' -> 'engine.fullLoad.knots[1]', ...) or a matrix as a list
    of rows ('engine.map.values[i,j]'), with Modelica's 1-based indices."""
    value = plant.data[name]
    expected = "a number, a list of numbers (array) or a list of equal-length lists of numbers (matrix)"
    if not isinstance(value, list):
        return {name: plant.get(name, "number", expected=expected)}
    if value and all(isinstance(row, list) for row in value):
        plant.used.add(name)
        if len({len(row) for row in value}) != 1 or not all(finite_number(v) for row in value for v in row):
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


