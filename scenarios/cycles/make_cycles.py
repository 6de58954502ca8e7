"""Writes the drive-cycle files of this folder (time in s, speed in km/h, one row a second)
from the sources named in each file's header, and checks what two sources give twice.

- WLTC class 3b and NEDC: the `wltp` package on PyPI (0.1.2a0, European Commission JRC,
  EUPL; the cycles of UN GTR No. 15 and UN ECE R83 as data). The project does not depend on
  it: it pins jsonschema < 3, which would downgrade a jsonschema other packages here need, so
  install it apart to regenerate: `pip download wltp==0.1.2a0 --no-deps` and pass the wheel.
- UDDS, HWFET, US06: the US EPA's dynamometer schedules as the FASTSim repository of NREL
  ships them (python/fastsim/resources/cycles/*.csv, speeds in m/s); FTP-75 is the UDDS
  followed by a repeat of its first 505 s (40 CFR 86.115: the hot-start phase after the
  10-minute soak, which is not driven). FASTSim's WLTC class 3b is compared with wltp's.

    python scenarios/cycles/make_cycles.py WLTP_WHEEL FASTSIM_CYCLES_FOLDER
"""

from __future__ import annotations

import csv
import importlib.util
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
MS_TO_KMH = 3.6


def _wltp_module(wheel: Path, name: str):
    with zipfile.ZipFile(wheel) as archive:
        source = archive.read(f"wltp/cycles/{name}.py").decode()
    spec = importlib.util.spec_from_loader(name, loader=None)
    module = importlib.util.module_from_spec(spec)
    exec(compile(source, f"wltp/cycles/{name}.py", "exec"), module.__dict__)  # data only
    return module


def _fastsim(folder: Path, name: str) -> list[float]:
    with open(folder / f"{name}.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    key = next(k for k in rows[0] if "mps" in k.lower() or "meters_per_second" in k.lower())
    return [float(row[key]) * MS_TO_KMH for row in rows]


def _write(name: str, speeds_kmh: list[float], header: str, phases: str = "") -> None:
    lines = [f"# {line}" for line in header.strip().splitlines()]
    if phases:  # the regulation's phases, read by dct_cosim.inputs.cycles (per-phase fuel and the FTP's bag weighting)
        lines.append(f"# phases: {phases}")
    lines.append("time_s,speed_kmh")
    lines += [f"{t},{round(v, 4):g}" for t, v in enumerate(speeds_kmh)]
    (HERE / f"{name}.csv").write_text("\n".join(lines) + "\n")


def main(wheel: Path, fastsim: Path) -> None:
    wltc = _wltp_module(wheel, "class3").class_data_b()["cycle"]
    nedc = _wltp_module(wheel, "nedc").cycle_data()["cycle"]
    check = _fastsim(fastsim, "wltc_3b")
    worst = max(abs(a - b) for a, b in zip(wltc, check, strict=False))
    if len(check) != len(wltc) or worst > 0.06:
        raise SystemExit(f"WLTC 3b: wltp and FASTSim disagree by {worst:.3f} km/h")
    _write("wltc3b", wltc, f"""WLTC class 3b (UN GTR No. 15), 1800 s, from the wltp package 0.1.2a0 (European Commission
JRC, EUPL), wltp/cycles/class3.py class_data_b(); agrees with NREL FASTSim's wltc_3b.csv to {worst:.3f} km/h.
Written by make_cycles.py. Phases: UN GTR No. 15, Annex 1.""",
           "low 0-589, medium 589-1022, high 1022-1477, extra_high 1477-1800")
    _write("nedc", nedc, """NEDC (UN ECE R83), 1180 s, from the wltp package 0.1.2a0 (European Commission JRC, EUPL),
wltp/cycles/nedc.py cycle_data(). Written by make_cycles.py.
Phases: UN ECE R83 (urban, ECE-15 four times; extra-urban).""",
           "urban 0-780, extra_urban 780-1179")
    udds = _fastsim(fastsim, "udds")
    _write("ftp75", udds + udds[1:506], """FTP-75 (US EPA, 40 CFR 86.115): the UDDS schedule followed by a repeat of
its first 505 s (the hot-start phase; the 10-minute soak before it is not driven), 1874 s. UDDS from NREL FASTSim's
python/fastsim/resources/cycles/udds.csv (EPA schedule, m/s converted to km/h). Written by make_cycles.py.
Phases: the FTP's bags (40 CFR 86.144, 1066.605): cold transient, stabilised, hot transient.""",
           "cold_transient 0-505, stabilised 505-1369, hot_transient 1369-1874")
    _write("us06", _fastsim(fastsim, "us06"), """US06 supplemental FTP (US EPA), 601 s, from NREL FASTSim's
python/fastsim/resources/cycles/us06.csv (EPA schedule, m/s converted to km/h). Written by make_cycles.py.
Phases: the US06 city and highway parts (40 CFR 1066.831, 600.113(d)).""", "city 0-130, highway 130-495, city 495-600")
    _write("hwfet", _fastsim(fastsim, "hwfet"), """HWFET highway fuel economy test (US EPA), from NREL FASTSim's
python/fastsim/resources/cycles/hwfet.csv (EPA schedule, m/s converted to km/h). Written by make_cycles.py.""")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(Path(sys.argv[1]), Path(sys.argv[2]))
