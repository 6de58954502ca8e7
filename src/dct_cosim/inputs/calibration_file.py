"""Calibration files: the TCU's clutch limits, launch and creep controllers, shift tables and
schedule, engine controller and limits, validated up front into a `Calibration`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dct_cosim.control.calibration import (
    RPM,
    SHIFT_TIME_BUDGET_S,
    Calibration,
    ClutchLimits,
    Driveability,
    DriveOff,
    Limits,
    Schedule,
    ShiftKind,
    ShiftType,
    Synchronizer,
)
from dct_cosim.control.shift_record import SEQUENCES
from dct_cosim.control.tables import Table1D, Table2D
from dct_cosim.files import ScenarioError, Table, in_range, positive, read_with_overrides
from dct_cosim.gearbox import MAX_FORWARD_GEARS, Shaft
from dct_cosim.inputs.vehicle import Vehicle


def _gear_table(table: Table, name: str, throttle: list[float]) -> dict[int, Table1D]:
    sub = table.get(name, "table", expected="a table of shift speed lines in km/h by gear (\"1\" = [...]), one "
                                            "speed per throttle breakpoint")
    result = {}
    for key in sub.data:
        if not key.isdigit() or not 1 <= int(key) <= MAX_FORWARD_GEARS:
            raise sub.error(key, f"a gear number 1..{MAX_FORWARD_GEARS} as key", key)
        values = sub.get(key, "numbers", check=lambda v: len(v) == len(throttle),
                         expected=f"{len(throttle)} speeds in km/h (one per schedule throttle)")
        result[int(key)] = Table1D(throttle, values, name=f"{name}.{key}")
    sub.finish()
    return result


def _curve(table: Table, name: str) -> Table1D:
    pairs = table.get(name, "pairs", expected="a list of [time_s, value] pairs")
    times, values = zip(*pairs, strict=True)
    return Table1D(times, values, name=name)


def _check_hysteresis(schedule: Table, lines: Schedule) -> None:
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


def _gains(table: Table, name: str) -> dict:
    sub = table.get(name, "table", expected="a table of PID gains kp, ki, kd (>= 0), optional derivative_filter_s")
    result = {k: sub.get(k, "number", check=lambda v: v >= 0, expected="number >= 0 (a gain)")
              for k in ("kp", "ki", "kd")}
    result["derivative_filter_s"] = sub.get("derivative_filter_s", "number", default=0.01, check=positive)
    sub.finish()
    return result


def _rpm(table: Table, name: str, low: float = 0.0, high: float = 20000.0) -> float:
    return table.get(name, "number", check=in_range(low, high),
                     expected=f"an engine speed in rpm, {low:g}..{high:g}") * RPM


def _shift_type(root: Table, kind: ShiftKind) -> tuple[ShiftType, Table]:
    """One [<shift type>] table: the torque-phase tables where the torque phase comes first,
    a handover time where it follows the inertia phase."""
    table = root.get(kind, "table", expected=f"a table: the {kind.replace('_', ' ')}'s phase times, tables and PID "
                                              f"({' then '.join(SEQUENCES[kind]).replace('_', ' ')})")
    torque_first = SEQUENCES[kind][0] == "torque_phase"
    shift = ShiftType(
        inertia_s=table.get("inertia_phase_design_s", "number", check=in_range(0.05, 2.0),
                            expected="a designed inertia phase in s, 0.05..2"),
        speed_pid=_gains(table, "speed_pid"),
        speed_margin=table.get("speed_margin", "number", check=in_range(0.0, 0.2), expected="a fraction 0..0.2"),
        torque_reduction=table.get("torque_reduction", "number", default=0.0, check=in_range(0.0, 0.9),
                                   expected="a share of the engine torque, 0..0.9"),
        engine_assist=table.get("engine_assist", "number", default=0.0, check=in_range(0.0, 1.0),
                                expected="a share of the inertia torque, 0..1"),
        engine_assist_lead_s=table.get("engine_assist_lead_s", "number", default=0.0, check=in_range(0.0, 0.5),
                                       expected="a lead time in s, 0..0.5"),
        min_drive_share=table.get("min_drive_share", "number", default=0.0, check=in_range(0.0, 0.9),
                                  expected="a share of the engine torque, 0..0.9"),
    )
    if torque_first:
        shift.off_going_torque = _curve(table, "off_going_torque_ratio")
        shift.on_coming_torque = _curve(table, "on_coming_torque_ratio")
        shift.torque_phase_timeout_s = table.get("torque_phase_timeout_s", "number", check=in_range(0.01, 2.0))
    else:
        shift.handover_s = table.get("handover_s", "number", check=in_range(0.01, 1.0),
                                     expected="a handover time in s, 0.01..1")
    return shift, table


def _array(vehicle: Vehicle, name: str) -> list[float]:
    """A Modelica array parameter of the vehicle data (`name[1]`, `name[2]`, ...) in its order."""
    prefix = f"{name}["
    values = {int(k[len(prefix):-1]): v for k, v in vehicle.parameters.items() if k.startswith(prefix)}
    return [values[i] for i in sorted(values)]


def _matrix(vehicle: Vehicle, name: str) -> dict[tuple[int, int], float]:
    """A Modelica matrix parameter of the vehicle data by its (row, column), counted from 1."""
    prefix = f"{name}["
    return {(int(i), int(j)): v for k, v in vehicle.parameters.items() if k.startswith(prefix)
            for i, j in [k[len(prefix):-1].split(",")]}


def _pedal_map(vehicle: Vehicle) -> Table1D | None:
    """The engine's pedal map as the engine controller knows it: the fraction of the way from drag
    to full-load torque against the pedal, averaged over the map's speeds (None without a map)."""
    knots = _array(vehicle, "engine.partLoad.knots_2")
    cells = _matrix(vehicle, "engine.partLoad.values")
    if not knots or not cells:
        return None
    rows = sorted({i for i, _ in cells})
    columns = sorted({j for _, j in cells})
    fractions = [sum(cells[(i, j)] for i in rows) / len(rows) for j in columns]
    return Table1D(knots, fractions, name="engine.partLoad")


def full_load_curve(vehicle: Vehicle) -> Table1D:
    """The engine's full-load curve from the vehicle data (the torque limit an ECU reports)."""
    knots, values = _array(vehicle, "engine.fullLoad.knots"), _array(vehicle, "engine.fullLoad.values")
    if not knots or len(knots) != len(values):
        raise ScenarioError(f"{vehicle.path}: key 'plant.engine.fullLoad.knots': expected the engine's full-load "
                            "curve (equal-length knots and values), found nothing")
    return Table1D(knots, values, name="engine.fullLoad")


def friction_fade(vehicle: Vehicle) -> dict[Shaft, Table2D] | None:
    """Each clutch's friction as the TCU knows it (the supplier's friction characteristic in the
    vehicle data): its friction coefficient against the facing temperature and the slip speed,
    over the reference one its commands refer to (None: the vehicle gives no friction table)."""
    fade: dict[Shaft, Table2D] = {}
    clutches: tuple[tuple[Shaft, str], ...] = (("odd", "clutch1"), ("even", "clutch2"))
    for shaft, clutch in clutches:
        reference = vehicle.parameters.get(f"{clutch}.mu_ref", 0.0)
        try:
            table = Table2D.from_parameters(vehicle.parameters, f"{clutch}.friction")
        except (KeyError, ValueError):
            return None
        if not table.knots_1 or reference <= 0.0:
            return None
        lowest = min(float(row.y.min()) for row in table.rows)
        if lowest <= 0.0:
            raise ScenarioError(f"{vehicle.path}: key 'plant.{clutch}.friction.values': expected friction "
                                f"coefficients above 0, found {lowest:g}")
        fade[shaft] = Table2D(table.knots_1, table.rows[0].x.tolist(),
                              [(row.y / reference).tolist() for row in table.rows], name=table.name)
    return fade


def load_calibration(path: Path | str, vehicle: Vehicle, overrides: dict[str, Any] | None = None) -> Calibration:
    """Read a calibration file (PID gains, tables, schedule) for a vehicle."""
    path = Path(path).resolve()
    root = Table(read_with_overrides(path, overrides), path)
    tables = {name: root.get(name, "table", expected=f"a table: {about}") for name, about in (
        ("clutch", "the clutches' actuator limits, clamp and lock detection"),
        ("drive_off", "when the car counts as stopped, launching, held and declutched"),
        ("launch", "launch control: engine speed target, take-up and PID"), ("creep", "creep: target speed and PID"),
        ("hill_hold", "the hill hold's grade, time and release"), ("synchronizer", "preselection settling"),
        ("shift", "what counts as a power-on shift"), ("schedule", "the shift schedule and its protections"))}
    clutch, drive_off, launch, creep = tables["clutch"], tables["drive_off"], tables["launch"], tables["creep"]
    hill, sync, shift, schedule = tables["hill_hold"], tables["synchronizer"], tables["shift"], tables["schedule"]
    throttle = schedule.get("throttle", "numbers", check=lambda v: all(0 <= x <= 1 for x in v)
                            and all(b > a for a, b in zip(v, v[1:], strict=False)),
                            expected="increasing throttle values in 0..1")
    launch_speed = _curve(launch, "engine_speed_rpm")
    launch_speed = Table1D(launch_speed.x, launch_speed.y * RPM, name="launch.engine_speed_rpm")
    gear_ratios = {gear: vehicle.gear_ratio(gear) for gear in vehicle.gearbox.gears}
    final_drive = {gear: vehicle.final_drive(gear) for gear in gear_ratios}
    shift_types = {}
    for kind in SEQUENCES:
        shift_types[kind], tables[kind] = _shift_type(root, kind)
    lines = Schedule(
        throttle=throttle,
        upshift_kmh=_gear_table(schedule, "upshift_kmh", throttle),
        downshift_kmh=_gear_table(schedule, "downshift_kmh", throttle),
        min_gear_time_s=schedule.get("min_gear_time_s", "number", check=in_range(0.0, 10.0)),
        kickdown_throttle=schedule.get("kickdown_throttle", "number", check=in_range(0.0, 1.0)),
        kickdown_max_speed=_rpm(schedule, "kickdown_max_rpm", 1000.0),
        kickdown_max_s=schedule.get("kickdown_max_s", "number", default=1.0, check=in_range(0.1, 5.0)),
        pedal_settle_rate=schedule.get("pedal_settle_per_s", "number", check=positive),
        upshift_speed=_rpm(schedule, "upshift_rpm", 1000.0),
        max_downshift_speed=_rpm(schedule, "max_downshift_rpm", 1000.0),
        over_speed=_rpm(schedule, "over_speed_rpm", 1000.0),
        min_drive_speed=_rpm(schedule, "min_drive_rpm"),
        reserve_acceleration=schedule.get("reserve_acceleration_mps2", "number", check=in_range(-5.0, 5.0)),
        preselect_hold_s=schedule.get("preselect_hold_s", "number", check=in_range(0.0, 10.0)),
        preselect_max_speed=_rpm(schedule, "preselect_max_rpm", 1000.0),
        preselect_acceleration=schedule.get("preselect_acceleration_mps2", "number", check=in_range(0.0, 5.0)),
    )
    top = vehicle.gearbox.top_gear  # a line for every gear of the vehicle's gearbox, and none more
    for name, first, last in (("upshift_kmh", 1, top - 1), ("downshift_kmh", 2, top)):
        table = getattr(lines, name)
        for gear in range(first, last + 1):
            if gear not in table:
                raise schedule.error(f"{name}.{gear}", f"a line for every gear {first}..{last} of the "
                                     f"{vehicle.gearbox.model}", missing=True)
        for gear in table:
            if not first <= gear <= last:
                raise schedule.error(f"{name}.{gear}", f"lines for gears {first}..{last} only: the vehicle's "
                                     f"{vehicle.gearbox.model} has {top} forward gears", gear)
    _check_hysteresis(schedule, lines)
    calibration = Calibration(
        top_gear=top,
        gear_ratios=gear_ratios,
        final_drive=final_drive,
        tire_radius=vehicle["vehicle.r_tire"],
        engine_inertia=vehicle.parameters.get("Ie", 0.2) + vehicle.parameters.get("I1", 0.06),
        engine_full_load=full_load_curve(vehicle),
        pedal_map=_pedal_map(vehicle),
        friction_fade=friction_fade(vehicle),
        clutch=ClutchLimits(
            max_capacity=clutch.get("max_capacity_Nm", "number", check=positive),
            clamp_margin=clutch.get("clamp_margin", "number", check=in_range(1.0, 5.0)),
            clamp_offset=clutch.get("clamp_offset_Nm", "number", check=in_range(0.0, 1000.0)),
            clamp_rate=clutch.get("clamp_rate_Nm_per_s", "number", check=positive),
            lock_slip=clutch.get("lock_slip_rad_s", "number", check=positive),
            lock_hold_s=clutch.get("lock_hold_s", "number", check=in_range(0.0, 1.0)),
            slip_detect=clutch.get("slip_detect_rad_s", "number", check=positive)),
        drive_off=DriveOff(
            launch_throttle=drive_off.get("launch_throttle", "number", check=in_range(0.0, 0.5)),
            standstill_kmh=drive_off.get("standstill_kmh", "number", check=in_range(0.0, 5.0)),
            brake_hold=drive_off.get("brake_hold_Nm", "number", check=positive),
            declutch_speed=_rpm(drive_off, "declutch_rpm"),
            vehicle_mass=drive_off.get("vehicle_mass_kg", "number", check=positive),
            launch_pid=_gains(launch, "pid"),
            launch_max=launch.get("max_capacity_Nm", "number", check=positive),
            launch_feed_forward=launch.get("feed_forward_ratio", "number", check=in_range(0.0, 2.0)),
            launch_rate=launch.get("take_up_rate_Nm_per_s", "number", check=positive),
            launch_speed=launch_speed,
            lockup_slip=_rpm(launch, "lockup_slip_rpm"),
            lockup_s=launch.get("lockup_s", "number", check=positive),
            anti_stall_speed=_rpm(launch, "anti_stall_rpm", 200.0),
            creep_pid=_gains(creep, "pid"),
            creep_max=creep.get("max_capacity_Nm", "number", check=positive),
            creep_speed_kmh=creep.get("target_speed_kmh", "number", check=in_range(0.5, 20.0)),
            creep_ramp_s=creep.get("target_ramp_s", "number", check=positive),
            hill_hold_grade=hill.get("min_grade", "number", check=in_range(0.0, 1.0)),
            hill_hold_s=hill.get("hold_s", "number", check=in_range(0.0, 30.0)),
            hill_hold_release_s=hill.get("release_s", "number", check=positive)),
        sync=Synchronizer(settle_s=sync.get("settle_s", "number", check=in_range(0.0, 2.0)),
                          slip=sync.get("slip_rad_s", "number", check=positive),
                          after_shift_s=sync.get("after_shift_s", "number", default=0.0, check=in_range(0.0, 2.0))),
        shifts=shift_types,
        schedule=lines,
        power_on_torque=shift.get("power_on_torque_Nm", "number", check=in_range(0.0, 200.0)),
        shift_time_limit_s=shift.get("time_limit_s", "number", check=in_range(0.1, 10.0)),
        torque_restore_rate=shift.get("torque_restore_Nm_per_s", "number", check=positive),
        jerk_target=shift.get("jerk_target_mps3", "number", check=in_range(0.5, 100.0)),
        shift_time_budget_s=shift.get("time_budget_s", "number", default=SHIFT_TIME_BUDGET_S,
                                      check=in_range(0.1, 10.0)),
    )
    limits = root.get("limits", "table", default=None, expected="a table: what the run-time monitor fails a run for")
    if limits is not None:
        tables["limits"] = limits
        calibration.limits = Limits(
            facing_temperature=limits.get("facing_temperature_C", "number", check=in_range(50.0, 1000.0)) + 273.15,
            engagement_energy_J=limits.get("engagement_energy_kJ", "number", check=positive) * 1e3,
            tie_up_Nm=limits.get("tie_up_Nm", "number", check=positive),
            lug_speed=limits.get("lug_rpm", "number", default=650.0, check=in_range(100.0, 3000.0)) * RPM,
            lug_s=limits.get("lug_s", "number", default=0.1, check=in_range(0.0, 10.0)))
    engine_control = root.get("engine_control", "table", default=None,
                              expected="a table: the engine controller's driveability functions")
    if engine_control is not None:
        tables["engine_control"] = engine_control
        calibration.driveability = Driveability(
            jerk_target=engine_control.get("jerk_target_mps3", "number", check=in_range(0.5, 100.0)),
            lag_s=engine_control.get("lag_s", "number", check=in_range(0.0, 2.0)),
            anti_jerk_gain=engine_control.get("anti_jerk_Nm_per_rad_s", "number", check=in_range(0.0, 100.0)),
            anti_jerk_limit=engine_control.get("anti_jerk_limit_Nm", "number", check=in_range(0.0, 500.0)))
    for table in (*tables.values(), root):
        table.finish()
    return calibration


