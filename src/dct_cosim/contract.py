"""The plant's contract: what the controller commands and what it measures, by name, and what a
plant FMU declares about each of them (causality, type, unit, start value) in its
modelDescription.

The names are the controller's side, declared here once: a row of inputs is `INPUTS` in this
order, a row of outputs `OUTPUTS`. A plant is anything that offers them: `read_contract` reads an
FMU's modelDescription and checks that every input is an input of type Real (or Integer where the
controller sends a gear) and every output an output, and says in one error every variable that is
missing, misnamed or of the wrong kind, before any run. The units, types and start values every
other module needs come from what it read, never typed again.
"""

from __future__ import annotations

from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path

from fmpy import read_model_description

INPUTS: tuple[str, ...] = (
    "throttle", "clutch1_capacity", "clutch2_capacity", "gear_odd", "gear_even", "grade", "brake_torque",
    "engine_torque_max", "engine_torque_min",
)
INTEGER_INPUTS = frozenset({"gear_odd", "gear_even"})  # the gear selections; every other input is Real
OUTPUTS: tuple[str, ...] = (
    "engine_speed", "engine_torque", "engine_torque_demand", "clutch_input_speed", "solid_shaft_speed",
    "hollow_shaft_speed",
    "transfer1_speed", "transfer2_speed", "output_shaft_speed", "wheel_speed", "vehicle_speed",
    "vehicle_acceleration", "input_shaft_torque", "output_shaft_torque", "clutch1_torque", "clutch2_torque",
    "clutch1_slip_speed", "clutch2_slip_speed", "sync_odd_slip_speed", "sync_even_slip_speed",
    "engine_work", "clutch1_loss", "clutch2_loss", "sync_loss", "damper_loss", "road_loss", "brake_loss",
    "stored_energy", "heat_stored", "heat_to_ambient", "clutch1_temperature", "clutch2_temperature",
    "centre_plate_temperature", "housing_temperature", "clutch1_friction_coefficient", "clutch2_friction_coefficient",
    "engine_stalled", "engine_fuel_cut", "fuel_flow", "fuel_mass", "wheel_brake_torque",
)


class ContractError(ValueError):
    """A plant that does not offer the contract; the message names every variable at fault."""


@dataclass(frozen=True)
class Port:
    """One variable of the contract as a plant declares it."""

    name: str
    causality: str        # input or output
    type: str             # Real or Integer
    unit: str             # "1" where the plant declares none
    start: float | None   # the declared start value (inputs), None where there is none
    description: str


@dataclass(frozen=True)
class Contract:
    """The contract as one plant FMU offers it."""

    source: str                         # the FMU it was read from
    ports: dict[str, Port]              # every input and output of the contract, by name
    parameters: dict[str, float]        # the plant's parameters and their start values

    def unit(self, name: str) -> str:
        return self.ports[name].unit

    @property
    def units(self) -> dict[str, str]:
        """The unit of every output and input, by name."""
        return {name: self.ports[name].unit for name in OUTPUTS + INPUTS}


def _number(value: object) -> float | None:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None


def nearest_name(name: str, names: list[str]) -> str | None:
    """The plant's name that `name` was most likely meant as: the same but for case and
    underscores (engineSpeed for engine_speed), else the closest spelling."""
    def plain(text: str) -> str:
        return text.replace("_", "").lower()
    same = [other for other in names if plain(other) == plain(name)]
    near = same or get_close_matches(name, names, n=1)
    return near[0] if near else None


def read_contract(fmu_path: str | Path) -> Contract:
    """The contract as the FMU at `fmu_path` declares it; a ContractError naming every variable
    that is missing (with the nearest name it has), not an input or an output, or of the wrong
    type."""
    path = Path(fmu_path)
    description = read_model_description(str(path))
    variables = {v.name: v for v in description.modelVariables}
    faults = []
    for name in INPUTS + OUTPUTS:
        causality = "input" if name in INPUTS else "output"
        kind = "Integer" if name in INTEGER_INPUTS else "Real"
        variable = variables.get(name)
        if variable is None:
            near = nearest_name(name, list(variables))
            faults.append(f"no {causality} {name!r}" + (f" (it has {near!r})" if near else ""))
        elif variable.causality != causality:
            faults.append(f"{name!r} is a{'n' if variable.causality[0] in 'aeiou' else ''} {variable.causality}, "
                          f"not an {causality}")
        elif causality == "input" and variable.type != kind:
            faults.append(f"input {name!r} is {variable.type}, expected {kind}")
        elif causality == "output" and variable.type not in ("Real", "Integer"):
            faults.append(f"output {name!r} is {variable.type}, expected Real")
    if faults:
        raise ContractError(f"{path}: not a plant for this controller: " + "; ".join(faults))
    ports = {name: Port(name, variables[name].causality, variables[name].type, variables[name].unit or "1",
                        _number(variables[name].start), variables[name].description or "")
             for name in INPUTS + OUTPUTS}
    parameters = {v.name: number for v in description.modelVariables
                  if v.causality == "parameter" and (number := _number(v.start)) is not None}
    return Contract(str(path), ports, parameters)
