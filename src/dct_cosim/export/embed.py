"""A scenario carried inside an FMU: its file, its vehicle, its calibration and its cycle copied
into one folder (the FMU's resources) with the overrides that point the scenario at the copies,
so that the FMU runs the same scenario wherever it is taken."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from dct_cosim.files import read_toml_file
from dct_cosim.inputs.cycles import CYCLE_DIR
from dct_cosim.inputs.scenario import Scenario, load_scenario

MANIFEST = "manifest.json"


def embed_scenario(scenario_path: Path | str, folder: Path) -> Scenario:
    """Copy the scenario at `scenario_path` and the files it names into `folder`; the scenario as
    it loads from there."""
    source = Path(scenario_path).resolve()
    scenario = load_scenario(source)  # refused here, naming the file and key, if it is not a scenario
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source, folder / "scenario.toml")
    shutil.copyfile(scenario.vehicle.path, folder / "vehicle.toml")
    shutil.copyfile(scenario.calibration_path, folder / "calibration.toml")
    overrides: dict[str, Any] = {"scenario.vehicle": "vehicle.toml", "scenario.calibration": "calibration.toml"}
    cycle = read_toml_file(source).get("driver", {}).get("cycle")
    if cycle is not None:
        named = Path(cycle)
        cycle_file = (source.parent / named) if named.suffix == ".csv" else CYCLE_DIR / f"{cycle}.csv"
        shutil.copyfile(cycle_file, folder / "cycle.csv")
        overrides["scenario.driver.cycle"] = "cycle.csv"
    (folder / MANIFEST).write_text(json.dumps({"source": source.name, "overrides": overrides}, indent=1) + "\n")
    return load_embedded(folder)


def load_embedded(folder: Path | str, overrides: dict[str, Any] | None = None) -> Scenario:
    """The scenario embedded in `folder`, with `overrides` by dotted path (calibration.launch.pid.kp)."""
    folder = Path(folder)
    manifest = json.loads((folder / MANIFEST).read_text())
    return load_scenario(folder / "scenario.toml", {**manifest["overrides"], **(overrides or {})})


def calibration_scalars(scenario: Scenario) -> dict[str, float | int]:
    """Every number of the scenario's calibration file that is not in a table, by dotted path
    (`launch.pid.kp`): what the controller FMU offers as its parameters."""
    values: dict[str, float | int] = {}

    def walk(table: dict, prefix: str) -> None:
        for key, value in table.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                values[prefix + key] = value

    walk(read_toml_file(scenario.calibration_path), "")
    return values
