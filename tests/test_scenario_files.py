"""Malformed scenario, vehicle and calibration files: one clear error naming file, key, expectation."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dct_cosim.inputs.scenario import ScenarioError, load_scenario
from dct_cosim.resources import SCENARIO_DIR

VEHICLE = SCENARIO_DIR / "vehicles" / "focus.toml"
CALIBRATION = SCENARIO_DIR / "calibration" / "focus.toml"

GOOD = f'''
name = "t"
vehicle = "{VEHICLE}"
calibration = "{CALIBRATION}"
duration_s = 1.0
[driver]
throttle = [[0.0, 0.2]]
'''


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def expect_error(path: Path, *fragments: str) -> str:
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_the_good_base_loads(tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD))
    assert scenario.duration_s == 1.0 and scenario.throttle == [(0.0, 0.2)]


def test_bundled_scenarios_all_load():
    for path in SCENARIO_DIR.glob("*.toml"):
        load_scenario(path)


def test_unknown_key(tmp_path):
    path = write(tmp_path, "durration = 3\n" + GOOD)
    expect_error(path, str(path), "unknown key 'durration'", "expected one of")


def test_unknown_nested_key(tmp_path):
    path = write(tmp_path, GOOD.replace("[driver]", "[driver]\nclutch = 1.0"))
    expect_error(path, "unknown key 'driver.clutch'")


def test_wrong_type(tmp_path):
    path = write(tmp_path, GOOD.replace("duration_s = 1.0", 'duration_s = "long"'))
    expect_error(path, "key 'duration_s'", "expected a duration in s", "found str 'long'")


def test_value_out_of_range(tmp_path):
    path = write(tmp_path, GOOD.replace("[[0.0, 0.2]]", "[[0.0, 1.7]]"))
    expect_error(path, "key 'driver.throttle'", "throttle values in 0..1", "1.7")


def test_times_must_increase(tmp_path):
    path = write(tmp_path, GOOD.replace("[[0.0, 0.2]]", "[[1.0, 0.2], [0.5, 0.3]]"))
    expect_error(path, "key 'driver.throttle'", "strictly increasing times")


def test_missing_key(tmp_path):
    path = write(tmp_path, GOOD.replace("duration_s = 1.0\n", ""))
    expect_error(path, "key 'duration_s'", "found nothing (missing)")


def test_missing_vehicle_file(tmp_path):
    path = write(tmp_path, GOOD.replace(str(VEHICLE), "vehicles/nowhere.toml"))
    expect_error(path, "key 'vehicle'", "expected an existing file", "nowhere.toml")


def test_missing_scenario_file(tmp_path):
    expect_error(tmp_path / "absent.toml", "absent.toml", "file not found")


def test_invalid_toml(tmp_path):
    path = write(tmp_path, GOOD + "[driver\n")
    expect_error(path, str(path), "not valid TOML")


def test_shift_entries_are_checked(tmp_path):
    path = write(tmp_path, GOOD + "[[shift]]\ntime_s = 0.5\nto_gear = 9\n")
    expect_error(path, "key 'shift[0].to_gear'", "a gear 1..7", "9")


def test_forced_shift_requests_must_be_in_order_and_change_gear(tmp_path):
    path = write(tmp_path, GOOD + "[[shift]]\ntime_s = 0.5\nto_gear = 2\n[[shift]]\ntime_s = 0.4\nto_gear = 3\n")
    expect_error(path, "key 'shift[1].time_s'", "after the previous shift")
    path = write(tmp_path, GOOD + "[[shift]]\ntime_s = 0.5\nto_gear = 3\n[[shift]]\ntime_s = 0.9\nto_gear = 3\n")
    expect_error(path, "key 'shift[1].to_gear'", "other than the previous request's 3")
    path = write(tmp_path, GOOD + "[[shift]]\ntime_s = 0.5\nto_gear = 7\n")  # the six-speed car has no 7th
    expect_error(path, "key 'shift.to_gear'", "a gear of the vehicle's DCT.Driveline (1..6)", "found 7")


def test_errors_in_the_calibration_name_the_calibration_file(tmp_path):
    calibration = tmp_path / "calibration.toml"
    calibration.write_text(CALIBRATION.read_text().replace("kp = 1.0", "kp = [1.0]", 1))
    path = write(tmp_path, GOOD.replace(str(CALIBRATION), str(calibration)))
    message = expect_error(path, str(calibration), "key 'launch.pid.kp'", "expected number", "a list of 1")
    assert re.search(r"calibration\.toml", message)


def test_errors_in_the_vehicle_name_the_vehicle_file(tmp_path):
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(VEHICLE.read_text().replace('"vehicle.m" = 1400.0', '"vehicle.m" = "heavy"'))
    path = write(tmp_path, GOOD.replace(str(VEHICLE), str(vehicle)))
    expect_error(path, str(vehicle), "key 'plant.vehicle.m'", "expected a number", "found str 'heavy'")


def test_array_parameters_in_the_vehicle_file_become_indexed_fmu_parameters(tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD))
    parameters = scenario.vehicle.parameters
    assert parameters["engine.fullLoad.knots[1]"] == 83.78 and parameters["engine.fullLoad.values[5]"] == 185.0
    assert "engine.fullLoad.values[9]" not in parameters
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(VEHICLE.read_text() + '"engine.map" = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]\n')
    matrix = load_scenario(write(tmp_path, GOOD.replace(str(VEHICLE), str(vehicle)))).vehicle.parameters
    assert matrix["engine.map[3,2]"] == 6.0 and matrix["engine.map[1,2]"] == 2.0


def test_a_ragged_matrix_in_the_vehicle_file_is_an_error(tmp_path):
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(VEHICLE.read_text() + '"engine.map" = [[1.0, 2.0], [3.0]]\n')
    path = write(tmp_path, GOOD.replace(str(VEHICLE), str(vehicle)))
    expect_error(path, str(vehicle), "key 'plant.engine.map'", "equal-length lists of numbers")


def test_an_array_element_can_be_overridden_by_its_fmu_name(tmp_path):
    from dct_cosim.inputs.vehicle import load_vehicle

    vehicle = load_vehicle(VEHICLE, {"plant.engine.fullLoad.values[5]": 190.0})
    assert vehicle["engine.fullLoad.values[5]"] == 190.0
    with pytest.raises(ScenarioError, match=r"no value at 'plant.engine.fullLoad.values\[9\]'"):
        load_vehicle(VEHICLE, {"plant.engine.fullLoad.values[9]": 190.0})


def test_values_given_to_one_load_do_not_reach_the_next_and_an_edited_file_is_read_again(tmp_path):
    # the parsed files are kept by their text for sweeps: each load works on its own copy
    key = "calibration.power_on_upshift.inertia_phase_design_s"
    plain = load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml")
    design = plain.calibration.shifts["power_on_upshift"].inertia_s
    changed = load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml", {key: design + 0.3})
    assert changed.calibration.shifts["power_on_upshift"].inertia_s == design + 0.3
    again = load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml")
    assert again.calibration.shifts["power_on_upshift"].inertia_s == design
    path = write(tmp_path, GOOD)
    assert load_scenario(path).duration_s == 1.0
    path.write_text(GOOD.replace("duration_s = 1.0", "duration_s = 2.5"))
    assert load_scenario(path).duration_s == 2.5


def test_the_tcu_takes_each_clutchs_friction_fade_from_the_vehicles_friction_table(tmp_path):
    from dct_cosim.control.protection import ClutchProtection

    scenario = load_scenario(write(tmp_path, GOOD))
    fade = scenario.calibration.friction_fade
    assert fade is not None and set(fade) == {"odd", "even"}
    # the table over mu_ref = 0.3: none at 20 degC and 10 rad/s, 0.195 / 0.3 at 350 degC, more slipping faster
    assert fade["odd"](293.15, 10.0) == pytest.approx(1.0) and fade["even"](623.15, 10.0) == pytest.approx(0.195 / 0.3)
    assert fade["odd"](498.15, 10.0) == pytest.approx(0.5 * (0.294 + 0.279) / 0.3)  # (between the rows)
    assert fade["odd"](293.15, 200.0) == pytest.approx(0.310 / 0.3)
    # the TCU's estimate scales each command by the inverse of the fade at its facing temperature
    cal = scenario.calibration
    protection = ClutchProtection(cal.protection, scenario.step_s, cal.engine_inertia, fade=fade)
    protection.facing["even"] = 623.15
    m = type("M", (), dict(clutch1_slip_speed=0.0, clutch2_slip_speed=0.0, clutch_input_speed=100.0,
                           engine_speed=100.0, engine_torque=50.0, vehicle_speed=0.0))()
    protection.update(0.0, m, {"odd": 0.0, "even": 0.0})
    assert protection.compensation["odd"] == pytest.approx(1.0 / fade["odd"](protection.facing["odd"], 0.0))
    assert protection.compensation["even"] == pytest.approx(1.0 / fade["even"](protection.facing["even"], 0.0))
    assert protection.compensation["even"] > 1.4
    # each command is the wanted torque times its compensation; a faded clutch is held to what the
    # actuator's limit lets it carry, and what the TCU wants with it
    capacity = {"odd": 100.0, "even": 500.0}
    limit = cal.clutch.max_capacity
    assert 500.0 * protection.compensation["even"] > limit
    clutch1, clutch2 = protection.actuate(capacity, limit)
    assert clutch1 == pytest.approx(100.0 * protection.compensation["odd"]) and clutch2 == pytest.approx(limit)
    assert capacity["odd"] == 100.0 and capacity["even"] == pytest.approx(limit / protection.compensation["even"])
    # a friction coefficient of zero or less would ask for an infinite command
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(VEHICLE.read_text().replace("[0.189, 0.195, 0.198, 0.202]]", "[0.189, 0.0, 0.198, 0.202]]", 1))
    path = write(tmp_path, GOOD.replace(str(VEHICLE), str(vehicle)))
    expect_error(path, str(vehicle), "key 'plant.clutch1.friction.values'", "above 0", "found 0")
