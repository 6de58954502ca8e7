"""The plant's internals the Python side reaches past the contract, declared once: the Modelica
instances whose states a settled start sets (speeds, twists, dog teeth, bristles, charges,
temperatures), the parameters it and the reference plant read, and the two small formulas both
take from the model's structure. `missing_states` checks a plant FMU's modelDescription for them,
as `contract.read_contract` checks the inputs and outputs."""

from __future__ import annotations

from collections.abc import Container, Mapping

from dct_cosim.gearbox import Gearbox, Shaft, sync_name

# states of a settled start (Modelica instance.variable)
VEHICLE_SPEED = "vehicle.w"             # rad/s at the wheels
OUTPUT_SHAFT_SPEED = "outputShaft.w"
ENGINE_SPEED = "engine.w"
CLUTCH_INPUT_SPEED = "clutchInput.w"    # the clutches' input side, behind the damper
SHAFT_SPEED: dict[Shaft, str] = {"odd": "solidShaft.w", "even": "hollowShaft.w"}
CHARGES = ("engine.charge_manifold", "engine.charge_cylinder")
HALF_SHAFT_TWIST = "halfShafts.phi_rel"
INPUT_SHAFT_TWIST = "inputShaft.phi_rel"
CLUTCH: dict[Shaft, str] = {"odd": "clutch1", "even": "clutch2"}  # the clutch instance of each shaft
PART_LOAD_MAP = "engine.partLoad"       # the engine's charge map (a Table2D's parameters)

# heat capacitors whose start temperature the model binds to a parameter: the FMU fixes such a
# start at build, so a run gives it from the parameter's value (a cold start, a hot day)
ENGINE_START_TEMPERATURE = "engineCooling.T_start"  # K, the engine's block and oil at the start
CLUTCH_AMBIENT_TEMPERATURE = "clutchThermal.T_ambient"  # K, the clutches' surroundings and their start
THERMAL_STARTS = {
    ENGINE_START_TEMPERATURE: ("engineCooling.engineBlock.T", "engineCooling.oil.T"),
    CLUTCH_AMBIENT_TEMPERATURE: tuple(f"clutchThermal.{part}.T" for part in (
        "facing1", "facing2", "pressurePlate1", "pressurePlate2", "centrePlate", "housing")),
}


def dog(gear: int) -> str:
    """The state of a gear's synchronizer that says its dog teeth are in (1)."""
    return f"{sync_name(gear)}.dog"


def bristle(element: str) -> str:
    """The bristle state of a friction element (a clutch or a synchronizer): its stick torque
    over its capacity."""
    return f"{element}.bristle"


def start_state_names(gearbox: Gearbox) -> tuple[str, ...]:
    """Every state a settled start of this gearbox may set."""
    return (VEHICLE_SPEED, OUTPUT_SHAFT_SPEED, ENGINE_SPEED, CLUTCH_INPUT_SPEED, *SHAFT_SPEED.values(), *CHARGES,
            HALF_SHAFT_TWIST, INPUT_SHAFT_TWIST, *(bristle(clutch) for clutch in CLUTCH.values()),
            *(state for gear in gearbox.gears for state in (dog(gear), bristle(sync_name(gear)))),
            *(state for states in THERMAL_STARTS.values() for state in states))


def missing_states(gearbox: Gearbox, variables: Container[str]) -> list[str]:
    """The settled start's states a plant's variables (its modelDescription's names) lack."""
    return [name for name in start_state_names(gearbox) if name not in variables]


def output_side_inertia(p: Mapping[str, float]) -> float:
    """kg m2 at the output shaft without the input shafts: the output shaft (I6) and the two
    transfer shafts through their final drives (I4 through ia1, I5 through ia2)."""
    return p["I6"] + p["I4"] * p["ia1"] ** 2 + p["I5"] * p["ia2"] ** 2


def wheel_side_inertia(p: Mapping[str, float]) -> float:
    """kg m2 at the wheels: the wheels' own and the car's mass (with its extra load) at the tyre radius."""
    return p["vehicle.J_wheels"] + (p["vehicle.m"] + p["vehicle.m_extra"]) * p["vehicle.r_tire"] ** 2


def overall_ratios(p: Mapping[str, float], gearbox: Gearbox) -> dict[int, float]:
    """Each gear's ratio from the engine side to the output shaft (reverse negative): its gear
    ratio times the final drive it reaches the output through."""
    def gear_ratio(gear: int) -> float:
        return -p["iR"] if gear == -1 else p[f"i{gear}"]
    return {gear: gear_ratio(gear) * p[gearbox.final_drive_parameter(gear)] for gear in gearbox.gears}
