"""The US EPA's test car list as the project keeps it (scenarios/vehicles/epa): one record per
test, read with the list's own column names, so that a car's vehicle file and its measured fuel
economy come from the same record."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from dct_cosim.resources import SCENARIO_DIR

EPA_DIR = SCENARIO_DIR / "vehicles" / "epa"


@dataclass(frozen=True)
class LabTest:
    """One test of one car: its road load, gearing and what it measured (unadjusted mpg)."""

    vehicle_id: str          # Test Vehicle ID
    car: str                 # make and model
    category: str            # FTP, HWY, US06, SC03 (Test Category)
    procedure: str           # Test Procedure Description (a cold-CO FTP is also category FTP)
    test_weight_lb: float
    target_abc: tuple[float, float, float]  # lbf, lbf/mph, lbf/mph^2
    axle_ratio: float
    n_per_v: float           # rpm per mph in top gear
    mpg: float               # RND_ADJ_FE (MPG)
    bags_mpg: tuple[float, ...]  # FE Bag 1..3 where the test has them (FTP: 3; US06: city, highway)


def load_test_records(path: Path) -> list[LabTest]:
    """Every test of a test-car-list extract (a CSV with '#' comment lines naming its source)."""
    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    records = []
    for row in csv.DictReader(lines):
        if row["FE_UNIT"] != "MPG":
            continue
        records.append(LabTest(
            vehicle_id=row["Test Vehicle ID"],
            car=f"{row['Represented Test Veh Make']} {row['Represented Test Veh Model']}",
            category=row["Test Category"], procedure=row["Test Procedure Description"],
            test_weight_lb=float(row["Equivalent Test Weight (lbs.)"]),
            target_abc=(float(row["Target Coef A (lbf)"]), float(row["Target Coef B (lbf/mph)"]),
                        float(row["Target Coef C (lbf/mph**2)"])),
            axle_ratio=float(row["Axle Ratio"]), n_per_v=float(row["N/V Ratio"]), mpg=float(row["RND_ADJ_FE"]),
            bags_mpg=tuple(float(row[f"FE Bag {n}"]) for n in (1, 2, 3) if row[f"FE Bag {n}"])))
    return records


def find_test(records: list[LabTest], vehicle_id: str, procedure: str) -> LabTest:
    """The one record of a car's test by its procedure ('Federal fuel 2-day exhaust (w/can load)',
    'HWFE', 'US06', ...)."""
    found = [r for r in records if r.vehicle_id == vehicle_id and r.procedure.startswith(procedure)]
    if len(found) != 1:
        raise LookupError(f"{len(found)} records of vehicle {vehicle_id} by procedure '{procedure}'")
    return found[0]
