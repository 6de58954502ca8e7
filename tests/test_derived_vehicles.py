"""A car of a family from its own numbers: a vehicle file on a base car with its EPA record."""

from __future__ import annotations

import pytest

from dct_cosim.files import ScenarioError
from dct_cosim.inputs.epa_records import EPA_DIR, find_test, load_test_records
from dct_cosim.inputs.vehicle import RoadLoad, load_vehicle
from dct_cosim.resources import SCENARIO_DIR

VEHICLES = SCENARIO_DIR / "vehicles"
ELANTRA = VEHICLES / "elantra_2022_7dct.toml"
RECORDS = EPA_DIR / "2022_test_cars_1.6_t-gdi.csv"


def _sibling(folder, body: str, base=ELANTRA):
    path = folder / "sibling.toml"
    path.write_text(f'[vehicle]\nname = "sibling"\nbase = "{base}"\n' + body)
    return path


def test_the_kona_is_the_elantra_on_its_own_record():
    kona, elantra = load_vehicle(VEHICLES / "kona_2022_7dct.toml"), load_vehicle(ELANTRA)
    record = find_test(load_test_records(RECORDS), "OS-U1G6TD125F", "Federal fuel")
    # its road load and mass are the record's
    road = RoadLoad.from_epa(record.test_weight_lb, *record.target_abc)
    assert kona["vehicle.m"] == pytest.approx(road.mass)
    assert kona["vehicle.f_roll"] * road.mass * 9.80665 == pytest.approx(road.F0, rel=1e-9)
    # its gearing: the final drives scaled to its axle ratio, the tyre its N/V implies in 7th
    assert kona["ia2"] == pytest.approx(record.axle_ratio)
    assert kona["ia1"] / kona["ia2"] == pytest.approx(elantra["ia1"] / elantra["ia2"])
    assert kona.rpm_per_mph() == pytest.approx(record.n_per_v, rel=1e-9)
    # its measured figures are the record's, and everything else is the Elantra's
    assert kona.measured == {"ftp75_mpg": 38.8, "hwfet_mpg": 50.4}
    assert "OS-U1G6TD125F" in kona.measured_source
    assert kona.gearbox is elantra.gearbox
    same = set(elantra.parameters) - {"vehicle.m", "vehicle.f_roll", "vehicle.f_speed", "vehicle.c_d", "ia1", "ia2",
                                      "vehicle.r_tire"}
    assert all(kona[name] == elantra[name] for name in same)


def test_a_siblings_own_plant_values_win_over_the_base_and_the_record(tmp_path):
    path = _sibling(tmp_path, f'[epa_record]\nfile = "{RECORDS}"\nvehicle_id = "OS-U1G6TD125F"\n'
                              '[plant]\nia1 = 4.0\nia2 = 3.17\n"vehicle.r_tire" = 0.33\n"engine.P_accessory" = 500.0\n')
    car = load_vehicle(path)
    assert (car["ia1"], car["ia2"], car["vehicle.r_tire"], car["engine.P_accessory"]) == (4.0, 3.17, 0.33, 500.0)
    # and the record's checks still hold them: a gearing off the record's axle ratio is refused
    path.write_text(path.read_text().replace("ia2 = 3.17", "ia2 = 3.0"))
    with pytest.raises(ScenarioError, match="key 'checks.axle_ratio'"):
        load_vehicle(path)


def test_a_car_tested_at_two_weights_names_the_key_that_picks_one(tmp_path):
    path = _sibling(tmp_path, f'[epa_record]\nfile = "{RECORDS}"\nvehicle_id = "DL3U1G6TA003F"\n', base=ELANTRA)
    with pytest.raises(ScenarioError, match="3375, 3500 lb: give key 'epa_record.test_weight_lb'"):
        load_vehicle(path)
    path = _sibling(tmp_path, f'[epa_record]\nfile = "{RECORDS}"\nvehicle_id = "DL3U1G6TA003F"\n'
                              "test_weight_lb = 3500\n", base=ELANTRA)
    assert load_vehicle(path).measured["ftp75_mpg"] == 35.7


@pytest.mark.parametrize(("body", "message"), [
    ('[epa_record]\nfile = "{records}"\nvehicle_id = "NOSUCHCAR"\n', "key 'epa_record.vehicle_id'"),
    ('[epa_record]\nfile = "nowhere.csv"\nvehicle_id = "OS-U1G6TD125F"\n', "nowhere.csv"),
    ('[epa_record]\nfile = "{records}"\nvehicle_id = "OS-U1G6TD125F"\n[road_load]\ntest_weight_lb = 3000.0\n',
     r"\[road_load\]: expected nothing: \[epa_record\] gives it"),
    ('[epa_record]\nfile = "{records}"\n', "key 'epa_record.vehicle_id'"),
])
def test_a_bad_record_is_named(tmp_path, body, message):
    with pytest.raises(ScenarioError, match=message):
        load_vehicle(_sibling(tmp_path, body.format(records=RECORDS)))


def test_a_base_that_is_missing_or_bases_on_itself_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="nowhere.toml: file not found"):
        load_vehicle(_sibling(tmp_path, "", base="nowhere.toml"))
    loop = tmp_path / "loop.toml"
    loop.write_text('[vehicle]\nname = "loop"\nbase = "loop.toml"\n')
    with pytest.raises(ScenarioError, match="bases on itself"):
        load_vehicle(loop)
