"""Vehicle files: the plant's parameters ([plant], FMU parameter values by name) and the
vehicle's name and description, validated up front."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dct_cosim.files import ScenarioError, Table, finite_number, read_with_overrides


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
    root = Table(read_with_overrides(path), path)
    meta = root.get("vehicle", "table", expected="a table: the vehicle's name and description")
    description = meta.get("description", "string", default="", expected="a string describing the vehicle")
    meta.get("name", "string", expected="a string: the vehicle's name")
    meta.finish()
    plant = root.get("plant", "table", expected="a table of FMU parameter values")
    parameters: dict[str, float] = {}
    for name in plant.data:
        parameters.update(plant_values(plant, name))
    plant.finish()
    root.finish()
    for key, value in (overrides or {}).items():
        _vehicle_override(parameters, key, value, path)
    for required in ("i1", "i2", "i3", "i4", "i5", "i6", "iR", "ia1", "ia2", "vehicle.r_tire"):
        if required not in parameters:
            raise plant.error(required, "a number", missing=True)
    return Vehicle(path, parameters, description)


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


