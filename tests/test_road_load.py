"""Road load from a car's public data: the EPA's test weight and target coefficients (or a coastdown
fit) in a vehicle file, converted once into the FMU's vehicle parameters, and the gearing checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from dct_cosim.files import ScenarioError
from dct_cosim.inputs.vehicle import MPH, POUND_FORCE, RoadLoad, load_vehicle
from dct_cosim.resources import SCENARIO_DIR

PAPER_CAR = SCENARIO_DIR / "vehicles" / "focus.toml"
# The 2022 Hyundai Elantra 1.6 T-GDI DCT's record (EPA 2022 test car list, test vehicle CN7U1G6TD142F)
ELANTRA = {"test_weight_lb": 3375.0, "target_A_lbf": 30.212, "target_B_lbf_per_mph": 0.09906,
           "target_C_lbf_per_mph2": 0.020926}


def _car(tmp_path: Path, road_load: dict, drop: tuple[str, ...] = ("vehicle.m", "vehicle.f_roll", "vehicle.c_d"),
         extra: str = "") -> Path:
    """The paper's car with its mass and road load taken out and a [road_load] table put in."""
    lines = [line for line in PAPER_CAR.read_text().splitlines()
             if not any(line.startswith(f'"{name}" =') for name in drop)]
    table = "\n".join(f"{key} = {value!r}" if not isinstance(value, str) else f'{key} = "{value}"'
                      for key, value in road_load.items())
    path = tmp_path / "car.toml"
    path.write_text("\n".join(lines) + f"\n[road_load]\n{table}\n{extra}")
    return path


def test_epa_coefficients_convert_to_si_as_computed_by_hand():
    road = RoadLoad.from_epa(*ELANTRA.values())
    # by hand: 3375 lb x 0.45359237; 30.212 lbf x 4.44822; 0.09906 x 4.44822 / 0.44704;
    # 0.020926 x 4.44822 / 0.44704^2
    assert road.mass == pytest.approx(1530.874, abs=1e-3)
    assert road.F0 == pytest.approx(134.390, abs=1e-3)
    assert road.F1 == pytest.approx(0.98569, abs=1e-5)
    assert road.F2 == pytest.approx(0.46578, abs=1e-5)
    # at 50 mph: 30.212 + 0.09906 x 50 + 0.020926 x 2500 = 87.483 lbf = 389.13 N, and so at any speed
    assert road.force(50 * MPH) == pytest.approx(389.130, abs=1e-3)
    a, b, c = ELANTRA["target_A_lbf"], ELANTRA["target_B_lbf_per_mph"], ELANTRA["target_C_lbf_per_mph2"]
    for mph in (5.0, 20.0, 45.0, 80.0):
        epa_lbf = a + b * mph + c * mph**2
        assert road.force(mph * MPH) == pytest.approx(epa_lbf * POUND_FORCE, rel=1e-12)


def test_a_vehicle_file_with_epa_figures_sets_the_plant(tmp_path):
    vehicle = load_vehicle(_car(tmp_path, {"source": "EPA 2022 test car list", **ELANTRA}))
    p = vehicle.parameters
    road = RoadLoad.from_epa(*ELANTRA.values())
    assert p["vehicle.m"] == road.mass
    speed = 22.0
    model = (p["vehicle.f_roll"] * p["vehicle.m"] * 9.80665 + p["vehicle.f_speed"] * speed
             + 0.5 * p["vehicle.rho_air"] * p["vehicle.c_d"] * p["vehicle.area"] * speed**2)
    assert model == pytest.approx(road.force(speed), rel=1e-12)
    # a coastdown fit in SI units gives the same plant
    fit = load_vehicle(_car(tmp_path, {"mass_kg": road.mass, "F0_N": road.F0, "F1_N_per_mps": road.F1,
                                       "F2_N_per_mps2": road.F2}))
    for name in ("vehicle.m", "vehicle.f_roll", "vehicle.f_speed", "vehicle.c_d"):
        assert fit.parameters[name] == pytest.approx(p[name], rel=1e-12)


def test_the_fmu_coasts_down_as_the_epa_polynomial_says(fmu, tmp_path):
    """m_eq dv/dt = -(F0 + F1 v + F2 v^2) has a closed form: with D = 4 F0 F2 - F1^2 > 0,
    v(t) = sqrt(D)/(2 F2) tan(atan((2 F2 v0 + F1)/sqrt(D)) - sqrt(D) t/(2 m_eq)) - F1/(2 F2)."""
    p = load_vehicle(_car(tmp_path, ELANTRA)).parameters
    names = ("vehicle.m", "vehicle.f_roll", "vehicle.f_speed", "vehicle.c_d", "vehicle.area", "vehicle.rho_air",
             "vehicle.r_tire", "vehicle.J_wheels")
    result = simulate_fmu(fmu("DCT.Examples.CoastDown"), stop_time=20.0, output_interval=1e-2,
                          start_values={name: p[name] for name in names})
    road, radius = RoadLoad.from_epa(*ELANTRA.values()), p["vehicle.r_tire"]
    m_eq = (p["vehicle.J_wheels"] + road.mass * radius**2) / radius**2
    root = math.sqrt(4 * road.F0 * road.F2 - road.F1**2)
    v0 = 100 * radius
    analytic = root / (2 * road.F2) * np.tan(np.arctan((2 * road.F2 * v0 + road.F1) / root)
                                             - root * result["time"] / (2 * m_eq)) - road.F1 / (2 * road.F2)
    assert result["speed"][-1] < 0.8 * v0          # it did slow down
    assert np.max(np.abs(result["speed"] - analytic)) < 1e-3


def test_road_load_errors_name_the_file_and_key(tmp_path):
    both = _car(tmp_path, {**ELANTRA, "F0_N": 100.0})
    with pytest.raises(ScenarioError, match=r"car\.toml: \[road_load\]: .*not both"):
        load_vehicle(both)
    with pytest.raises(ScenarioError, match=r"car\.toml: \[road_load\]: .*not neither"):
        load_vehicle(_car(tmp_path, {"source": "nowhere"}))
    with pytest.raises(ScenarioError, match=r"key 'road_load\.target_C_lbf_per_mph2': expected the EPA target "
                                            r"coefficient C, lbf/mph\^2, found nothing"):
        load_vehicle(_car(tmp_path, {k: v for k, v in ELANTRA.items() if k != "target_C_lbf_per_mph2"}))
    with pytest.raises(ScenarioError, match=r"key 'road_load\.test_weight_lb': expected a number > 0"):
        load_vehicle(_car(tmp_path, {**ELANTRA, "test_weight_lb": -3375.0}))
    with pytest.raises(ScenarioError, match=r"key 'plant\.vehicle\.m': expected nothing: \[road_load\] sets it"):
        load_vehicle(_car(tmp_path, ELANTRA, drop=("vehicle.f_roll", "vehicle.c_d")))
    with pytest.raises(ScenarioError, match=r"key 'plant\.vehicle\.area': expected a number > 0 .*missing"):
        load_vehicle(_car(tmp_path, ELANTRA, drop=("vehicle.m", "vehicle.f_roll", "vehicle.c_d", "vehicle.area")))
    with pytest.raises(ScenarioError, match=r"unknown key 'road_load\.target_D'"):
        load_vehicle(_car(tmp_path, {**ELANTRA, "target_D": 1.0}))


def test_gearing_checks(tmp_path):
    vehicle = load_vehicle(PAPER_CAR)
    # N/V in top gear by hand: i6 ia1 = 0.667 x 3.762; x 0.44704 / 0.2975 m x 60 / 2 pi
    assert vehicle.rpm_per_mph() == pytest.approx(0.667 * 3.762 * 0.44704 / 0.2975 * 60 / (2 * math.pi), rel=1e-12)
    assert vehicle.rpm_per_mph() == pytest.approx(36.006, abs=1e-3)
    good = _car(tmp_path, ELANTRA, extra="[checks]\naxle_ratio = 4.158\nn_per_v_rpm_per_mph = 35.5\n")
    load_vehicle(good)
    with pytest.raises(ScenarioError, match=r"key 'checks\.axle_ratio': expected one of the final drives ia1 = 3\.762"):
        load_vehicle(_car(tmp_path, ELANTRA, extra="[checks]\naxle_ratio = 3.61\n"))
    with pytest.raises(ScenarioError, match=r"key 'checks\.n_per_v_rpm_per_mph': expected the \[plant\] gearing's "
                                            r"36\.01 rpm/mph in top gear within 2 %"):
        load_vehicle(_car(tmp_path, ELANTRA, extra="[checks]\nn_per_v_rpm_per_mph = 30.0\n"))


def test_a_car_s_measured_figures_are_read_with_their_source():
    focus = load_vehicle(SCENARIO_DIR / "vehicles" / "focus_2012_dps6.toml")
    # the label's 28 city / 38 highway mpg unadjusted by 40 CFR 600.210-12(a)(2)'s derived formulas
    assert focus.measured == {"ftp75_mpg": round(1.1805 / (1 / 28 - 0.003259), 1),
                              "hwfet_mpg": round(1.3466 / (1 / 38 - 0.001376), 1)} == {"ftp75_mpg": 36.4,
                                                                                        "hwfet_mpg": 54.0}
    assert "40 CFR 600.210" in focus.measured_source and load_vehicle(PAPER_CAR).measured == {}


def test_measured_figures_errors_name_the_key(tmp_path):
    with pytest.raises(ScenarioError, match=r"key 'measured\.source': expected a string naming"):
        load_vehicle(_car(tmp_path, ELANTRA, extra="[measured]\nftp75_mpg = 35.6\n"))
    with pytest.raises(ScenarioError, match=r"key 'measured\.ftp75_bags_mpg': expected three mpg"):
        load_vehicle(_car(tmp_path, ELANTRA, extra='[measured]\nsource = "x"\nftp75_bags_mpg = [35.2, 34.1]\n'))
    with pytest.raises(ScenarioError, match=r"unknown key 'measured\.wltc_mpg'"):
        load_vehicle(_car(tmp_path, ELANTRA, extra='[measured]\nsource = "x"\nwltc_mpg = 40.0\n'))
