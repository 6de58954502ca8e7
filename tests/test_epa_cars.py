"""Production cars held to their laboratory figures: each car of scenarios/cars driven through the
EPA's tests, its vehicle file's [measured] figures the yardstick (+-5 %, as the EPA's own test to
test spread allows a model to be believed)."""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.cosim.master import run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

TESTS = ("ftp75", "hwfet", "us06")
# fresh worker processes: a forked worker can inherit a lock another thread of the test process held
SPAWN = multiprocessing.get_context("spawn")


def _drive(name: str) -> dict:
    result = run(load_scenario(SCENARIO_DIR / "cars" / f"{name}.toml"), progress=False)
    return {"status": result.status, "error": result.error, "cycle": compute_metrics(result)["cycle"]}


@pytest.fixture(scope="module")
def focus(fmu) -> dict:
    fmu()
    with ProcessPoolExecutor(max_workers=2, mp_context=SPAWN) as pool:  # the three tests on both cores
        return dict(zip(TESTS, pool.map(_drive, [f"{name}_focus_dps6" for name in TESTS]), strict=True))


def test_the_focus_drives_the_epa_tests_within_their_tolerance(focus):
    for name, outcome in focus.items():
        assert outcome["status"] == "ok", (name, outcome["error"])
        cycle = outcome["cycle"]
        assert cycle["outside_tolerance_share"] <= 0.02, name
        assert all(p["complete"] for p in cycle["phases"].values()), name
    ftp = focus["ftp75"]["cycle"]["ftp75_composite"]
    # the cold start (25 degC) costs bag 1 fuel against bag 3, as a car's does (the Elantra: +10.9 %)
    assert 0.02 < ftp["cold_start_extra_fuel"] < 0.25
    # US06 is the hardest of the three: more fuel per mile than the highway test
    assert focus["us06"]["cycle"]["mpg"] < focus["hwfet"]["cycle"]["mpg"]


def test_the_focus_ftp75_is_within_5_percent_of_the_car(focus):
    measured = focus["ftp75"]["cycle"]["against_measured"]["ftp75"]
    assert math.isfinite(measured["model_mpg"]) and abs(measured["error"]) <= 0.05, measured


# The model's misses on the EPA's measured maps (issue 40): the error of the model's mpg against the
# car's measured, as the runs give it now. Each is held where it is (within a point), so that a change
# of the model that moves it shows; a move the other way than expected is no less news.
KNOWN_MISSES = {("focus", "hwfet"): -0.103}
KNOWN_MISS_BAND = 0.01


@pytest.mark.fmu  # builds the FMU itself
@pytest.mark.parametrize(("car", "name"), sorted(KNOWN_MISSES))
def test_the_known_misses_have_not_moved(car, name, request):
    outcome = request.getfixturevalue(car)[name]
    error = outcome["cycle"]["against_measured"][name]["error"]
    assert abs(error - KNOWN_MISSES[car, name]) <= KNOWN_MISS_BAND, (car, name, error)


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="on the Mazda 2.0 L's measured map HWFET reads 10.3 % low against a label-derived "
                          "figure, with the paper's gearing, not the DPS6's (issue 40)")
def test_the_focus_hwfet_is_within_5_percent_of_the_car(focus):
    measured = focus["hwfet"]["cycle"]["against_measured"]["hwfet"]
    assert abs(measured["error"]) <= 0.05, measured


@pytest.fixture(scope="module")
def elantra(fmu) -> dict:
    fmu("DCT.Driveline7")
    with ProcessPoolExecutor(max_workers=2, mp_context=SPAWN) as pool:
        return dict(zip(TESTS, pool.map(_drive, [f"{name}_elantra_7dct" for name in TESTS]), strict=True))


def test_the_elantra_drives_the_city_and_highway_tests_and_its_cold_start_costs_what_the_car_s_does(elantra):
    # the seven-speed car through the FTP-75 and HWFET, within the tolerance band, every phase driven,
    # in all seven gears on the highway; bag 1 against bag 3 within 5 % of the record's (+10.9 %)
    from dct_cosim.inputs.epa_records import EPA_DIR, find_test, load_test_records

    for name in ("ftp75", "hwfet"):
        outcome = elantra[name]
        assert outcome["status"] == "ok", (name, outcome["error"])
        assert outcome["cycle"]["outside_tolerance_share"] <= 0.02, name
        assert all(p["complete"] for p in outcome["cycle"]["phases"].values()), name
    assert "7" in elantra["hwfet"]["cycle"]["time_in_gear_s"]
    measured = elantra["ftp75"]["cycle"]["against_measured"]
    record_ratio = measured["bag3"]["measured_mpg"] / measured["bag1"]["measured_mpg"]
    model_ratio = measured["bag3"]["model_mpg"] / measured["bag1"]["model_mpg"]
    assert abs(model_ratio / record_ratio - 1.0) <= 0.05, (model_ratio, record_ratio)
    # the vehicle file's figures are the EPA record's
    records = load_test_records(EPA_DIR / "2022_test_cars_1.6_t-gdi.csv")
    for key, procedure in (("ftp75", "Federal fuel"), ("hwfet", "HWFE"), ("us06", "US06")):
        assert elantra[key]["cycle"]["against_measured"][key]["measured_mpg"] == \
            find_test(records, "CN7U1G6TD142F", procedure).mpg, key
    ftp = find_test(records, "CN7U1G6TD142F", "Federal fuel")
    assert [measured[f"bag{n}"]["measured_mpg"] for n in (1, 2, 3)] == list(ftp.bags_mpg)


def test_the_elantra_ftp75_and_its_bags_are_within_5_percent_of_its_record(elantra):
    measured = elantra["ftp75"]["cycle"]["against_measured"]
    for key in ("ftp75", "bag1", "bag3"):
        assert abs(measured[key]["error"]) <= 0.05, (key, measured[key])
    # bag 2 (the stabilised, low-speed phase) is the known miss: +6.3 % mpg, held within a point
    assert abs(measured["bag2"]["error"] - 0.063) <= KNOWN_MISS_BAND, measured["bag2"]


def test_the_elantra_hwfet_is_within_5_percent_of_its_record(elantra):
    assert abs(elantra["hwfet"]["cycle"]["against_measured"]["hwfet"]["error"]) <= 0.05


def test_the_elantra_drives_the_us06_within_5_percent_of_its_record(elantra):
    # the US06's full-pedal launch: the 1-2 torque phase of a short first gear with the engine still
    # accelerating hard, where the on-coming clutch would back-drive the off-going one (a tie-up)
    # but for the torque phase's end on it
    outcome = elantra["us06"]
    assert outcome["status"] == "ok", outcome["error"]
    assert abs(outcome["cycle"]["against_measured"]["us06"]["error"]) <= 0.05


@pytest.fixture(scope="module")
def kona(fmu) -> dict:
    fmu("DCT.Driveline7")
    with ProcessPoolExecutor(max_workers=2, mp_context=SPAWN) as pool:
        return dict(zip(("ftp75", "hwfet"), pool.map(_drive, ["ftp75_kona_7dct", "hwfet_kona_7dct"]), strict=True))


def test_a_sibling_nobody_tuned_is_within_5_percent_of_its_record(kona):
    # the Kona: the Elantra's powertrain on the Kona's own EPA record (its vehicle file gives nothing
    # else); measured -2.7 % (FTP-75) and -1.7 % (HWFET)
    for name, outcome in kona.items():
        assert outcome["status"] == "ok", (name, outcome["error"])
        assert abs(outcome["cycle"]["against_measured"][name]["error"]) <= 0.05, (name, outcome["cycle"])


# The city test against the highway test in fuel per distance (the highway's mpg over the city's), the
# model's against the car's: the Elantra's record 1.46, the Focus's label 1.48, the Kona's 1.30. The
# Elantra and the Focus read low (their city driving too frugal against their highway), held within
# a point where the runs give them now; the Kona is within 5 %.
RATIO_MISSES = {"elantra": -0.080, "focus": -0.073}


@pytest.mark.fmu  # builds the FMU itself
@pytest.mark.parametrize("car", ["elantra", "focus", "kona"])
def test_the_city_to_highway_ratio_against_the_cars(car, request):
    outcome = request.getfixturevalue(car)
    city, highway = (outcome[name]["cycle"]["against_measured"][name] for name in ("ftp75", "hwfet"))
    error = (highway["model_mpg"] / city["model_mpg"]) / (highway["measured_mpg"] / city["measured_mpg"]) - 1.0
    if car in RATIO_MISSES:
        assert abs(error - RATIO_MISSES[car]) <= KNOWN_MISS_BAND, (car, error)
    else:
        assert abs(error) <= 0.05, (car, error)
