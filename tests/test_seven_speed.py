"""The seven-speed driveline (DCT.Driveline7) and a car that has it: every gear's kinematic ratio,
the gearbox a vehicle file names carried to the FMU, the TCU and the schedule, and a refusal of a
gear or a plant the car does not have."""

from __future__ import annotations

import pytest

from dct_cosim.cosim.master import make_plant, run
from dct_cosim.files import ScenarioError
from dct_cosim.gearbox import SEVEN_SPEED, SIX_SPEED, shaft_of
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

ELANTRA = SCENARIO_DIR / "vehicles" / "elantra_2022_7dct.toml"
CALIBRATION = SCENARIO_DIR / "calibration" / "elantra_2022_7dct.toml"
PAPER_CAR, PAPER_CALIBRATION = SCENARIO_DIR / "vehicles" / "focus.toml", SCENARIO_DIR / "calibration" / "focus.toml"
PEDAL = "[driver]\nthrottle = [[0.0, 0.2]]\n"


def _scenario(folder, body: str, vehicle=ELANTRA, calibration=CALIBRATION):
    path = folder / "seven.toml"
    path.write_text(f'name = "seven"\nvehicle = "{vehicle}"\ncalibration = "{calibration}"\n' + body)
    return load_scenario(path)


def test_every_gear_of_the_seven_speed_turns_the_engine_at_its_ratio(tmp_path, fmu):
    # moving in each gear, the pedal holding the car: engine speed / wheel speed is that gear's
    # ratio times its final drive (1, 2, 4, 5 through ia1; 3, 6, 7 through ia2), and the gear's
    # synchronizer on its shaft is locked
    fmu("DCT.Driveline7")
    plant = make_plant(model=SEVEN_SPEED.model)
    try:
        for gear in SEVEN_SPEED.forward_gears:
            start = f"[start]\ngear = {gear}\nvehicle_speed_kmh = {12.0 * gear + 8.0}\n"
            scenario = _scenario(tmp_path, f"duration_s = 0.5\nschedule = false\n{start}{PEDAL}")
            result = run(scenario, plant=plant, progress=False)
            assert result.status == "ok", (gear, result.error)
            vehicle = scenario.vehicle
            ratio = vehicle.gear_ratio(gear) * vehicle.final_drive(gear)
            assert vehicle.final_drive(gear) == vehicle["ia2" if gear in (3, 6, 7) else "ia1"]
            engine, wheel = result.signal("engine_speed")[-1], result.signal("wheel_speed")[-1]
            assert engine / wheel == pytest.approx(ratio, rel=2e-3), gear   # (the half shafts' twist)
            slip = result.signal(f"sync_{shaft_of(gear)}_slip_speed")[-1]
            assert abs(slip) < 1e-3, gear
    finally:
        plant.close()


def test_the_vehicle_file_names_its_gearbox_and_the_rest_follows(tmp_path):
    scenario = _scenario(tmp_path, "duration_s = 1.0\n" + PEDAL)
    assert scenario.vehicle.gearbox is SEVEN_SPEED and scenario.calibration.top_gear == 7
    assert set(scenario.calibration.gear_ratios) == {1, 2, 3, 4, 5, 6, 7, -1}
    assert scenario.vehicle.rpm_per_mph() == pytest.approx(35.5, rel=0.02)  # the EPA record's N/V, in 7th
    paper = load_scenario(SCENARIO_DIR / "upshift_1_2.toml")
    assert paper.vehicle.gearbox is SIX_SPEED and paper.calibration.top_gear == 6
    # a gear the car does not have, a calibration for another gearbox: refused, naming the key
    with pytest.raises(ScenarioError, match="shift.to_gear.*DCT.Driveline \\(1..6\\)"):
        _scenario(tmp_path, "duration_s = 1.0\n[[shift]]\ntime_s = 0.5\nto_gear = 7\n" + PEDAL,
                  vehicle=PAPER_CAR, calibration=PAPER_CALIBRATION)
    with pytest.raises(ScenarioError, match="upshift_kmh.6.*lines for gears 1..5 only"):
        _scenario(tmp_path, "duration_s = 1.0\n" + PEDAL, vehicle=PAPER_CAR)
    with pytest.raises(ScenarioError, match="upshift_kmh.6.*a line for every gear 1..6"):
        _scenario(tmp_path, "duration_s = 1.0\n" + PEDAL, calibration=PAPER_CALIBRATION)


def test_a_plant_of_another_gearbox_fails_the_run_saying_why(tmp_path, fmu):
    fmu()
    scenario = _scenario(tmp_path, "duration_s = 0.2\n[driver]\nthrottle = [[0.0, 0.0]]\n")
    plant = make_plant(model=SIX_SPEED.model)
    try:
        result = run(scenario, plant=plant, progress=False)
    finally:
        plant.close()
    assert result.status == "failed" and "DCT.Driveline" in result.error and "DCT.Driveline7" in result.error


def test_the_ssp_command_packages_each_car_with_the_fmu_of_its_gearbox(tmp_path, fmu):
    import zipfile

    from dct_cosim.cli import main

    fmu("DCT.Driveline7")
    assert main(["ssp", "--vehicle", str(ELANTRA), "--out", str(tmp_path / "elantra.ssp")]) == 0
    names = zipfile.ZipFile(tmp_path / "elantra.ssp").namelist()
    assert "resources/Driveline7.fmu" in names and "resources/elantra_2022_7dct.ssv" in names
    # the six-speed package holds the six-speed cars only; a seven-speed car in it is refused
    assert main(["ssp", "--out", str(tmp_path / "six.ssp")]) == 0
    assert not any("elantra" in name for name in zipfile.ZipFile(tmp_path / "six.ssp").namelist())
    assert main(["ssp", "--vehicle", str(PAPER_CAR), "--vehicle", str(ELANTRA), "--out", str(tmp_path / "x.ssp")]) == 2
    assert not (tmp_path / "x.ssp").exists()
