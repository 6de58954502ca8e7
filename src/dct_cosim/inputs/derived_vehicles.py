"""A car of a family given by its own numbers: a vehicle file that names a base car
([vehicle] base) takes every table of it and replaces what it gives itself, and a car's EPA
test record ([epa_record]: the test car list's file and the car's test vehicle ID) gives its
road load, its gearing checks, its measured fuel economy and the two numbers of its gearing the
record fixes: the final drives scaled to its axle ratio, the tyre's rolling radius its N/V
implies. A sibling of a bundled car then needs no number that is not its own."""

from __future__ import annotations

import copy
import math
from pathlib import Path

from dct_cosim.files import ScenarioError, Table, read_toml_file
from dct_cosim.gearbox import DEFAULT, GEARBOXES
from dct_cosim.inputs.cycles import MILE
from dct_cosim.inputs.epa_records import LabTest, load_test_records

MPH = MILE / 3.6   # m/s
REPLACED_WHOLE = ("road_load", "checks", "measured", "epa_record")  # a car's own, never merged key by key
RECORD_TABLES = ("road_load", "checks", "measured")  # what [epa_record] gives
OWN_PLANT, BASE_AXLE = "_own_plant", "_base_axle_ratio"  # what with_base tells apply_epa_record
PROCEDURES = {"ftp75": "Federal fuel", "hwfet": "HWFE", "us06": "US06"}


def with_base(data: dict, path: Path, seen: tuple[Path, ...] = ()) -> dict:
    """The file's tables over its base car's ([vehicle] base, a path relative to the file): [plant]
    key by key, [vehicle] key by key (the base's name and description never carried over), and
    [road_load], [checks], [measured], [epa_record] whole."""
    meta = data.get("vehicle")
    base_name = Table(meta if isinstance(meta, dict) else {}, path, "vehicle.").get(
        "base", "string", default=None, check=lambda v: bool(v.strip()),
        expected="the path of the base car's vehicle file, relative to this one (its tables are taken; this "
                 "file's replace them)")
    if base_name is None:
        return data
    base_path = (path.parent / base_name).resolve()
    if base_path in seen or base_path == path:
        raise ScenarioError(f"{path}: key 'vehicle.base': {base_name} bases on itself")
    base = with_base(read_toml_file(base_path), base_path, (*seen, path))
    merged = copy.deepcopy(base)
    merged["vehicle"] = {k: v for k, v in base.get("vehicle", {}).items() if k not in ("name", "description")}
    for table, values in data.items():
        if table in REPLACED_WHOLE or not isinstance(values, dict) or table not in merged:
            merged[table] = copy.deepcopy(values)
        else:
            merged[table].update(copy.deepcopy(values))
    if "epa_record" in data:   # the record replaces the base's own figures
        for table in RECORD_TABLES:
            if table not in data:
                merged.pop(table, None)
    merged["vehicle"].pop("base", None)
    merged[OWN_PLANT] = set(data.get("plant", {})) | set(data.get(OWN_PLANT, set()))
    merged[BASE_AXLE] = base.get("checks", {}).get("axle_ratio")
    return merged


def apply_epa_record(data: dict, path: Path) -> dict:
    """[epa_record] turned into the tables it stands for, and the [plant] gearing the record fixes
    (the final drives scaled from the base car's axle ratio to the record's; the rolling radius
    from the record's N/V in top gear), unless the file's own [plant] gives them."""
    own_plant, base_axle = data.pop(OWN_PLANT, None), data.pop(BASE_AXLE, None)
    table = Table(data, path).get("epa_record", "table", default=None,
                                  expected="a table: the car's EPA test record (file, vehicle_id)")
    if table is None:
        return data
    del data["epa_record"]
    records_file = (path.parent / table.get("file", "string", expected="the test car list extract (a CSV path "
                                                                        "relative to the vehicle file)")).resolve()
    vehicle_id = table.get("vehicle_id", "string", expected="the car's Test Vehicle ID in that list")
    weight = table.get("test_weight_lb", "number", default=None,
                       expected="the equivalent test weight, lb, where the ID was tested at more than one")
    table.finish()
    for given in RECORD_TABLES:
        if given in data:
            raise ScenarioError(f"{path}: [{given}]: expected nothing: [epa_record] gives it")
    try:
        records = [r for r in load_test_records(records_file) if r.vehicle_id == vehicle_id
                   and (weight is None or r.test_weight_lb == weight)]
    except OSError as missing:
        raise table.error("file", "a readable test car list extract", str(records_file)) from missing
    by_test = {test: _one(records, procedure, path, vehicle_id) for test, procedure in PROCEDURES.items()}
    ftp = by_test["ftp75"]
    if ftp is None:
        raise table.error("vehicle_id", f"a car with a 'Federal fuel' test in {records_file.name}", vehicle_id)
    a, b, c = ftp.target_abc
    data["road_load"] = {"source": f"EPA test car list, {vehicle_id} ({records_file.name})",
                         "test_weight_lb": ftp.test_weight_lb, "target_A_lbf": a, "target_B_lbf_per_mph": b,
                         "target_C_lbf_per_mph2": c}
    data["checks"] = {"axle_ratio": ftp.axle_ratio, "n_per_v_rpm_per_mph": ftp.n_per_v}
    measured: dict = {"source": f"EPA test car list, {vehicle_id} ({records_file.name})"}
    for test, record in by_test.items():
        if record is not None:
            measured[f"{test}_mpg"] = record.mpg
    if len(ftp.bags_mpg) == 3:
        measured["ftp75_bags_mpg"] = list(ftp.bags_mpg)
    data["measured"] = measured
    plant = data.setdefault("plant", {})
    own: set[str] = set(plant) if own_plant is None else own_plant   # without a base, all of [plant] is its own
    if not {"ia1", "ia2"} & own:
        _scale_final_drives(plant, base_axle, ftp, path)
    if "vehicle.r_tire" not in own:
        _rolling_radius(plant, data, ftp)
    return data


def _one(records: list[LabTest], procedure: str, path: Path, vehicle_id: str) -> LabTest | None:
    found = [r for r in records if r.procedure.startswith(procedure)]
    if len(found) > 1:
        weights = sorted({r.test_weight_lb for r in found})
        raise ScenarioError(f"{path}: [epa_record]: {len(found)} '{procedure}' tests of {vehicle_id}"
                            + (f" at {', '.join(f'{w:g}' for w in weights)} lb: give key 'epa_record.test_weight_lb'"
                               if len(weights) > 1 else ""))
    return found[0] if found else None


def _scale_final_drives(plant: dict, base_axle: object, record: LabTest, path: Path) -> None:
    if not isinstance(base_axle, (int, float)) or base_axle <= 0:
        raise ScenarioError(f"{path}: [epa_record]: the base car's [checks] axle_ratio is needed to scale its final "
                            "drives to the record's (or give [plant] ia1 and ia2)")
    for name in ("ia1", "ia2"):
        plant[name] = float(plant[name]) * record.axle_ratio / float(base_axle)


def _rolling_radius(plant: dict, data: dict, record: LabTest) -> None:
    gearbox = GEARBOXES.get(data.get("vehicle", {}).get("driveline", DEFAULT.model), DEFAULT)
    top = gearbox.top_gear
    overall = float(plant[f"i{top}"]) * float(plant[gearbox.final_drive_parameter(top)])
    plant["vehicle.r_tire"] = overall * MPH * 60.0 / (2.0 * math.pi * record.n_per_v)
