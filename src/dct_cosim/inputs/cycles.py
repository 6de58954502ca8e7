"""Drive cycles: speed traces from files (scenarios/cycles), and how well a run followed one.

A cycle file is a CSV of `time_s,speed_kmh` rows with `#` comment lines naming its source
(scenarios/cycles/make_cycles.py writes the bundled ones); a comment line `# phases: name
start-end, ...` names the regulation's phases (the FTP's bags, the WLTC's speed phases, the
US06's city and highway parts; a name given twice is one phase in two parts). Fuel volume and
CO2 use EN 228 petrol: 0.745 kg/l, carbon mass fraction 0.865 (CO2 by carbon balance, 3.17 kg
per kg of fuel).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dct_cosim.resources import SCENARIO_DIR

CYCLE_DIR = SCENARIO_DIR / "cycles"
KMH = 1 / 3.6
FUEL_DENSITY = 0.745       # kg/l, EN 228 petrol
CARBON_MASS_FRACTION = 0.865  # EN 228 petrol (E0); the EPA's test fuels are 0.86-0.87
CO2_PER_FUEL = CARBON_MASS_FRACTION * 44.0095 / 12.0107  # kg CO2 per kg of fuel burnt, by carbon balance
US_GALLON = 3.785411784    # l
MILE = 1.609344            # km
BAND_KMH, BAND_S = 2.0, 1.0  # WLTP speed tolerance, UN GTR No. 15


class CycleError(ValueError):
    """A cycle file is missing or malformed."""


@dataclass(frozen=True)
class Phase:
    """A part of a cycle the regulation accounts for apart: from `start` to `end` (s)."""

    name: str
    start: float
    end: float


@dataclass
class Cycle:
    name: str
    path: Path
    time: np.ndarray     # s, increasing
    speed: np.ndarray    # m/s
    phases: tuple[Phase, ...] = ()

    @property
    def duration_s(self) -> float:
        return float(self.time[-1])


MAX_CYCLE_KMH = 250.0  # km/h: a plausibility bound on a cycle's speeds (the scenario's start speed has it too)
MAX_CYCLE_S = 3600.0   # s: a run's longest duration


def load_cycle(name_or_path: str, relative_to: Path | None = None) -> Cycle:
    """A bundled cycle by name (`wltc3b`, `ftp75`, `nedc`, `us06`, `hwfet`) or a CSV file."""
    candidate = Path(name_or_path)
    if candidate.suffix != ".csv":
        path = CYCLE_DIR / f"{name_or_path}.csv"
        if not path.is_file():
            known = ", ".join(sorted(p.stem for p in CYCLE_DIR.glob("*.csv")))
            raise CycleError(f"no bundled cycle '{name_or_path}' (bundled: {known}; or give a .csv file)")
    else:
        path = (relative_to / candidate) if relative_to and not candidate.is_absolute() else candidate
    if not path.is_file():
        raise CycleError(f"{path}: cycle file not found")
    try:  # UTF-8, with or without the BOM a spreadsheet's "CSV UTF-8" puts first; CRLF or LF
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as bad:
        raise CycleError(f"{path}: not UTF-8 text (save the cycle as CSV UTF-8)") from bad
    phases = _phases(path, [line for line in text.splitlines() if line.startswith("# phases:")])
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    if not lines or lines[0].replace(" ", "") != "time_s,speed_kmh":
        raise CycleError(f"{path}: expected a header 'time_s,speed_kmh' after the comment lines")
    rows = []
    for number, line in enumerate(lines[1:], 2):
        try:
            t, v = (float(x) for x in line.split(","))
        except ValueError as bad:
            raise CycleError(f"{path}: row {number} ('{line}'): expected two numbers, time in s and speed in km/h") \
                from bad
        rows.append((t, v))
    table = np.array(rows)
    if len(table) < 2 or np.any(np.diff(table[:, 0]) <= 0) or np.any(table[:, 1] < 0) or \
            not np.all(np.isfinite(table)):
        raise CycleError(f"{path}: expected at least two rows, strictly increasing times and speeds >= 0")
    fastest = int(np.argmax(table[:, 1]))
    if table[fastest, 1] > MAX_CYCLE_KMH:
        raise CycleError(f"{path}: row {fastest + 2}: {table[fastest, 1]:.4g} km/h is no speed a car drives "
                         f"(at most {MAX_CYCLE_KMH:g} km/h)")
    if table[-1, 0] - table[0, 0] > MAX_CYCLE_S:
        raise CycleError(f"{path}: the cycle lasts {table[-1, 0] - table[0, 0]:g} s, more than a run may "
                         f"({MAX_CYCLE_S:g} s): split it")
    for phase in phases:
        if phase.start < table[0, 0] or phase.end > table[-1, 0]:
            raise CycleError(f"{path}: phase '{phase.name}' ({phase.start:g}-{phase.end:g} s) lies outside the "
                             f"cycle's {table[0, 0]:g}-{table[-1, 0]:g} s")
    return Cycle(path.stem, path, table[:, 0], table[:, 1] * KMH, phases)


def _phases(path: Path, lines: list[str]) -> tuple[Phase, ...]:
    """`# phases: cold_transient 0-505, stabilised 505-1369, ...`: parts in time order, not overlapping."""
    if len(lines) > 1:
        raise CycleError(f"{path}: more than one '# phases:' line")
    if not lines:
        return ()
    phases: list[Phase] = []
    for item in lines[0].removeprefix("# phases:").split(","):
        name, _, span = item.strip().partition(" ")
        start, _, end = span.strip().partition("-")
        try:
            phase = Phase(name, float(start), float(end))
        except ValueError:
            phase = None
        if phase is None or not name.isidentifier() or not phase.end > phase.start:
            raise CycleError(f"{path}: phases: '{item.strip()}': expected a name and its start-end in s "
                             "('stabilised 505-1369')")
        if phases and phase.start < phases[-1].end:
            raise CycleError(f"{path}: phases: '{item.strip()}' starts before '{phases[-1].name}' ends")
        phases.append(phase)
    return tuple(phases)


def outside_band(time: np.ndarray, speed: np.ndarray, cycle: Cycle, band_kmh: float = BAND_KMH,
                 band_s: float = BAND_S) -> np.ndarray:
    """Where the speed lies outside the tolerance band: the trace's lowest and highest speed
    within +-band_s, widened by band_kmh (UN GTR No. 15)."""
    fine = np.arange(cycle.time[0], cycle.time[-1] + 0.05, 0.1)
    trace = np.interp(fine, cycle.time, cycle.speed)
    width = int(round(band_s / 0.1))
    padded = np.pad(trace, width, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * width + 1)
    low, high = windows.min(axis=1), windows.max(axis=1)
    lower = np.interp(time, fine, low) - band_kmh * KMH
    upper = np.interp(time, fine, high) + band_kmh * KMH
    return (speed < lower - 1e-9) | (speed > upper + 1e-9)
