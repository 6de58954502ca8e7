"""A car's calibration from its data (schedule_design, `dct-cosim design-schedule`): the base's
lines at the base car's engine speeds on the car's gearing, moved where the rev limiter needs it,
the car's mass and clutch torques; the bundled car calibrations are what the tool writes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dct_cosim.cli import main
from dct_cosim.cosim.master import run
from dct_cosim.files import read_toml_file
from dct_cosim.inputs.calibration_file import load_calibration
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.inputs.schedule_design import design_for, design_schedule, engine_rise
from dct_cosim.inputs.vehicle import POUND, load_vehicle
from dct_cosim.resources import SCENARIO_DIR

VEHICLES, CALIBRATIONS = SCENARIO_DIR / "vehicles", SCENARIO_DIR / "calibration"
PAPER, PAPER_CALIBRATION = VEHICLES / "focus.toml", CALIBRATIONS / "focus.toml"
CARS = {"elantra_2022_7dct": "elantra_2022_7dct", "focus_2012_dps6": "focus_2012_dps6"}
RPM = math.pi / 30


def _speed(vehicle, gear, kmh):
    return kmh / 3.6 / vehicle["vehicle.r_tire"] * vehicle.gear_ratio(gear) * vehicle.final_drive(gear)


def test_the_lines_keep_the_base_cars_engine_speeds_unless_the_limiter_moves_them():
    car, paper = load_vehicle(VEHICLES / "elantra_2022_7dct.toml"), load_vehicle(PAPER)
    base = read_toml_file(PAPER_CALIBRATION)
    design = design_schedule(car, paper, base, PAPER_CALIBRATION)
    throttle = base["schedule"]["throttle"]
    cut = car["engine.w_limit"] - car["engine.w_limit_band"]
    torque_phase = base["power_on_upshift"]["off_going_torque_ratio"][-1][0]
    moved = 0
    for gear, row in design.upshift_kmh.items():
        source = min(gear, 5)
        for column, kmh in enumerate(row):
            wanted = _speed(paper, source, base["schedule"]["upshift_kmh"][str(source)][column])
            start = _speed(car, gear, kmh)
            if abs(start - wanted) < 0.1 / 3.6 / car["vehicle.r_tire"] * car.gear_ratio(gear) * car.final_drive(gear):
                continue
            # a moved line: the engine's rise over the torque phase ends at the limiter's first cut
            moved += 1
            assert start < wanted
            rise = engine_rise(car, gear, start, throttle[column], torque_phase)
            assert start + rise == pytest.approx(cut, abs=1.0), (gear, column)
    assert moved >= 1 and any("1-2 at throttle 1" in line for line in design.limited)
    # the Elantra's 1st gains this much at full load in the torque phase: its 1-2 at full pedal is early
    assert engine_rise(car, 1, 500.0, 1.0, torque_phase) / RPM > 1200
    for gear, row in design.downshift_kmh.items():
        assert all(down <= 0.9 * up + 0.05 for down, up in zip(row, design.upshift_kmh[gear - 1], strict=True))
    assert design.vehicle_mass_kg == pytest.approx(car["vehicle.m"] - 300 * POUND, abs=0.1)
    peak = max(v for k, v in car.parameters.items() if k.startswith("engine.fullLoad.values"))
    assert design.torques_Nm["clutch", "max_capacity_Nm"] == pytest.approx(350.0 * peak / 185.0, abs=0.1)


@pytest.mark.parametrize("car", sorted(CARS))
def test_the_bundled_car_calibrations_are_what_the_tool_writes(tmp_path, car):
    vehicle = load_vehicle(VEHICLES / f"{car}.toml")
    out = tmp_path / "calibration.toml"
    design_for(vehicle, load_vehicle(PAPER), PAPER_CALIBRATION, out)
    bundled = CALIBRATIONS / f"{CARS[car]}.toml"
    assert out.read_text() == bundled.read_text(), f"regenerate: dct-cosim design-schedule {car} --force"
    load_calibration(bundled, vehicle)


def test_the_command_writes_a_new_file_and_replaces_one_only_when_told(tmp_path, capsys):
    out = tmp_path / "car.toml"
    vehicle = str(VEHICLES / "elantra_2022_7dct.toml")
    assert main(["design-schedule", vehicle, "--out", str(out)]) == 0
    assert "1-2 at throttle 1" in capsys.readouterr().out
    written = out.read_text()
    out.write_text("mine\n")
    assert main(["design-schedule", vehicle, "--out", str(out)]) == 2
    assert out.read_text() == "mine\n" and "--force" in capsys.readouterr().err
    assert main(["design-schedule", vehicle, "--out", str(out), "--force"]) == 0
    assert out.read_text() == written
    assert main(["design-schedule", str(tmp_path / "nowhere.toml"), "--out", str(tmp_path / "x.toml")]) == 2
    assert "nowhere.toml: file not found" in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()


@pytest.mark.parametrize(("car", "gear", "kmh", "low"), [("focus", 2, 25.0, 0.97), ("elantra_2022_7dct", 3, 40.0, 0.92),
                                                        ("focus_2012_dps6", 1, 12.0, 0.92)])
def test_the_designed_engine_rise_is_the_plants(tmp_path, fmu, car, gear, kmh, low):
    # full pedal in a gear: the engine's rise over a torque phase's 0.46 s as the design reckons it,
    # against the plant's. The design leaves out the gearbox's losses (a few % on the production cars),
    # so it reckons a little high: the side that shifts early. Measured 0.98-1.00 on the paper's car,
    # 0.94-0.97 on the Focus DPS6, 0.92-0.97 on the Elantra once its boost has built.
    vehicle = load_vehicle(VEHICLES / f"{car}.toml")
    fmu(vehicle.gearbox.model)
    path = tmp_path / "rise.toml"
    path.write_text(f'name = "rise"\nvehicle = "{VEHICLES / car}.toml"\ncalibration = "{CALIBRATIONS / car}.toml"\n'
                    f"schedule = false\nduration_s = 3.0\nrecord_step_s = 0.001\n[start]\ngear = {gear}\n"
                    f"vehicle_speed_kmh = {kmh}\n[driver]\nthrottle = [[0.0, 1.0]]\n")
    result = run(load_scenario(path), progress=False)
    assert result.status == "ok", result.error
    time, engine = result.time, result.signal("engine_speed")
    for start in (1.5, 1.75):
        first, last = int(np.searchsorted(time, start)), int(np.searchsorted(time, start + 0.46))
        assert engine[last] < car_cut(vehicle)  # the rise is the engine's own, short of the limiter
        ratio = (engine[last] - engine[first]) / engine_rise(vehicle, gear, engine[first], 1.0, 0.46)
        assert low <= ratio <= 1.02, (start, ratio)


def car_cut(vehicle) -> float:
    return vehicle["engine.w_limit"] - vehicle["engine.w_limit_band"]
