"""ASAM MDF4 files through asammdf: a run's time series, metadata and shift events written as
calibration engineers' tools expect them, and measured MDF4 logs read for comparison.

A run writes one channel group at its communication step (every plant output and applied
input, with its unit), the shift phases as MDF events, and in the file header the scenario,
vehicle and calibration files with a SHA-256 of each. Samples are appended in chunks, so a
long run need not be copied into the file at once.

A measured log is read through a mapping file (TOML), as a CSV log is:

    [columns]
    engine_speed = { channel = "EngSpd" }               # declared unit rpm -> rad/s
    vehicle_speed = { channel = "VehSpd" }              # km/h -> m/s
    output_shaft_torque = { channel = "DrvShftTrq", scale = 1.0 }

Each channel keeps its own time base (channels recorded at different rates are compared on
the simulation's); its declared unit is converted to the SI unit of the model's signals.
"""

from __future__ import annotations

import hashlib
import math
from html import escape
from pathlib import Path

import numpy as np

from dct_cosim.contract import INPUTS, OUTPUTS
from dct_cosim.cosim.result import RunResult

CHUNK = 10_000  # samples appended per block

# declared unit -> (factor, offset) to the SI unit of the model's signals
UNITS: dict[str, tuple[float, float]] = {
    "rad/s": (1.0, 0.0), "1/s": (1.0, 0.0), "rpm": (math.pi / 30, 0.0), "1/min": (math.pi / 30, 0.0),
    "min-1": (math.pi / 30, 0.0), "m/s": (1.0, 0.0), "km/h": (1 / 3.6, 0.0), "mph": (0.44704, 0.0),
    "N.m": (1.0, 0.0), "Nm": (1.0, 0.0), "N m": (1.0, 0.0), "N*m": (1.0, 0.0), "kN.m": (1e3, 0.0),
    "Pa": (1.0, 0.0), "kPa": (1e3, 0.0), "bar": (1e5, 0.0), "mbar": (1e2, 0.0), "K": (1.0, 0.0),
    "degC": (1.0, 273.15), "°C": (1.0, 273.15), "C": (1.0, 273.15), "m/s2": (1.0, 0.0), "m/s^2": (1.0, 0.0),
    "g": (9.80665, 0.0), "s": (1.0, 0.0), "ms": (1e-3, 0.0), "m": (1.0, 0.0), "km": (1e3, 0.0), "J": (1.0, 0.0),
    "kJ": (1e3, 0.0), "W": (1.0, 0.0), "kW": (1e3, 0.0), "kg": (1.0, 0.0), "kg/s": (1.0, 0.0), "g/s": (1e-3, 0.0),
    "1": (1.0, 0.0), "": (1.0, 0.0), "-": (1.0, 0.0), "%": (0.01, 0.0),
}


class MdfError(ValueError):
    """An MDF4 file or its mapping cannot be used; the message names the file and channel."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _header(result: RunResult) -> str:
    scenario = result.scenario
    files = {"scenario": scenario.path, "vehicle": scenario.vehicle.path, "calibration": scenario.calibration_path}
    lines = [f"<TX>dct-cosim run of {escape(scenario.name)}: status {escape(result.status)}</TX>",
             "<common_properties>"]
    lines += [f'<e name="{kind}">{escape(str(path))} sha256={_sha256(path)}</e>' for kind, path in files.items()]
    lines.append("</common_properties>")
    return "<HDcomment>" + "".join(lines) + "</HDcomment>"


def _shift_events(result: RunResult):
    from asammdf.blocks import v4_blocks
    from asammdf.blocks import v4_constants as v4c

    events = []
    for shift in result.shifts:
        name = f"shift {shift['from_gear']}-{shift['to_gear']}"
        start = shift["start_s"]
        marks = [(start, f"{name} start")]
        marks += [(phase["start_s"], f"{name} {phase['phase'].replace('_', ' ')} start")
                  for phase in shift.get("phases", [])]
        end = shift.get("end_s")
        if end is not None:
            marks.append((end, f"{name} end ({shift.get('outcome', '')})"))
        for time, label in marks:
            event = v4_blocks.EventBlock(sync_base=int(round(time * 1e6)), sync_factor=1e-6,
                                         event_type=v4c.EVENT_TYPE_MARKER)
            event.name = label
            event.comment = label
            events.append(event)
    return events


def write_mdf(result: RunResult, path: Path | str) -> Path:
    """Write a run as timeseries.mf4 (outputs and applied inputs, units, metadata, shift events)."""
    from asammdf import MDF, Signal

    path = Path(path)
    names = OUTPUTS + INPUTS

    def block(start: int) -> tuple[np.ndarray, np.ndarray]:
        time, outputs, inputs = result.rows(start, start + CHUNK)
        return time, np.column_stack([outputs, inputs]) if len(time) else np.empty((0, len(names)))

    mdf = MDF(version="4.10")
    mdf.header.comment = _header(result)
    time, table = block(0)
    group = mdf.append([Signal(table[:, i].astype(float), time, name=name,
                               unit=result.units.get(name, ""), comment=name) for i, name in enumerate(names)],
                       comment=f"{result.scenario.name} at {result.scenario.step_s:g} s")
    for start in range(CHUNK, len(result.times), CHUNK):  # block by block: a long run is never whole in memory
        time, table = block(start)
        mdf.extend(group, [(time, None)] + [(table[:, i].astype(float), None) for i in range(len(names))])
    for event in _shift_events(result):
        mdf.events.append(event)
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def read_channels(path: Path | str) -> tuple[dict[str, tuple[np.ndarray, np.ndarray, str]], dict[str, list[int]]]:
    """Every channel of an MDF file: name -> (time, samples, declared unit), samples as floats
    where they are numbers; a name that is in several groups (two rasters) is there as
    'name[group g]' for each, and in the second dict with its groups."""
    from asammdf import MDF

    path = Path(path)
    try:
        mdf = MDF(path)
    except Exception as error:  # asammdf raises many kinds on a file that is not MDF
        raise MdfError(f"{path}: not a readable MDF file ({type(error).__name__}: {error})") from error
    channels, ambiguous = {}, {}
    try:
        for name, places in mdf.channels_db.items():
            if name in ("time", "t"):
                continue
            groups = sorted({group for group, _ in places})
            for group, index in places:
                signal = mdf.get(name, group=group, index=index)
                samples = np.asarray(signal.samples)
                if samples.dtype.kind in "fiub":
                    samples = samples.astype(float)
                entry = (np.asarray(signal.timestamps, float), samples, str(signal.unit or ""))
                # a name in two groups (two rasters) is there once per group: 'name[group 1]'
                channels[name if len(groups) == 1 else f"{name}[group {group}]"] = entry
            if len(groups) > 1:
                ambiguous[name] = groups
    finally:
        mdf.close()
    return channels, ambiguous


def to_si(path: Path, channel: str, samples: np.ndarray, unit: str) -> np.ndarray:
    """Samples in the SI unit of the model's signals, from the unit the file declares."""
    conversion = UNITS.get(unit.strip())
    if conversion is None:
        raise MdfError(f"{path}: channel {channel!r}: unit {unit!r} cannot be converted "
                       f"(known: {', '.join(sorted(u for u in UNITS if u))})")
    factor, offset = conversion
    return samples * factor + offset
