"""A suite file (TOML): the scenarios a team holds to their baselines (globs relative to the
file), the signals and metrics to hold, and their tolerance bands (docs/ci.md):

    name = "focus battery"                      # default: the file's name
    scenarios = ["battery/*.toml", "upshift_1_2.toml"]
    signals = ["engine_speed", "vehicle_speed"]  # default: compare.DEFAULT_SIGNALS
    metrics = ["*"]                             # patterns over metric names (the default: all)
    ignore = ["driveability.*"]                 # patterns left out (wall_s always is)
    fmu = "plants/Driveline.fmu"                # default: the project's FMU for each car's gearbox
    require_same = ["fmu"]                      # a baseline made otherwise is an error, not a pass
    align = { signal = "vehicle_speed", value = 1.0 }

    [bands.metrics]
    "shifts.*.peak_jerk_mps3" = { rel = 0.03, abs = 0.2 }
    "*" = { rel = 0.01 }
    [bands.signals]
    engine_speed = { abs = 2.0, range = 0.01 }

A metric's name is its dotted path in metrics.json (`shifts.0.peak_jerk_mps3`,
`energy_J.heat.imbalance`, `driveability.events.2.features.torque_hole_mps2`). A value holds
when |run - baseline| <= abs + rel * |baseline|, plus, for a signal, range * the range of the
baseline's signal, at every sample. The first pattern matching a name gives its band; a name no
pattern matches has the zero band: it must match exactly (equal inputs give bit-identical runs).
Text values (a shift's kind, the run's status) must be equal.
"""

from __future__ import annotations

import fnmatch
import glob
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dct_cosim.analysis.compare import DEFAULT_SIGNALS, MODEL_SIGNALS
from dct_cosim.contract import nearest_name
from dct_cosim.files import ScenarioError, Table, read_toml_file

ALWAYS_IGNORED = ("wall_s",)      # metrics that differ from run to run of the same inputs
PROVENANCE = ("dct_cosim", "fmu", "files")  # what require_same may name
SIGNAL_BAND_KEYS = {"abs": "in the signal's unit", "rel": "a fraction of the baseline's value at the sample",
                    "range": "a fraction of the baseline signal's range"}
METRIC_BAND_KEYS = {"abs": "in the metric's unit", "rel": "a fraction of the baseline's value"}


class SuiteError(ScenarioError):
    """A suite file or a baseline folder is malformed."""


@dataclass(frozen=True)
class Band:
    """A tolerance: |run - baseline| <= abs + rel * |baseline| + range * (the baseline signal's range)."""

    abs: float = 0.0
    rel: float = 0.0
    range: float = 0.0

    def allowed(self, baseline: float | np.ndarray) -> float | np.ndarray:
        """What a run may differ from `baseline` by: at each sample of a signal, or for one value
        (whose range is nothing)."""
        spread = float(np.ptp(baseline)) if np.size(baseline) else 0.0
        return self.abs + self.rel * np.abs(baseline) + self.range * spread

    def text(self) -> str:
        parts = [f"{name} {getattr(self, name):g}" for name in ("abs", "rel", "range") if getattr(self, name)]
        return ", ".join(parts) if parts else "zero (exact)"


@dataclass
class Suite:
    """A validated suite file."""

    path: Path
    name: str
    cases: dict[str, Path]                 # case name (its path from the suite's folder) -> scenario file
    signals: list[str]
    metrics: list[str]                     # patterns held
    ignore: list[str]                      # patterns left out
    metric_bands: list[tuple[str, Band]]   # first match wins
    signal_bands: list[tuple[str, Band]]
    fmu: Path | None = None
    require_same: list[str] = field(default_factory=list)
    align: tuple[str, float] | None = None

    def metric_band(self, name: str) -> Band:
        return next((band for pattern, band in self.metric_bands if fnmatch.fnmatchcase(name, pattern)), Band())

    def signal_band(self, name: str) -> Band:
        return next((band for pattern, band in self.signal_bands if fnmatch.fnmatchcase(name, pattern)), Band())

    def holds(self, metric: str) -> bool:
        def matches(patterns: Iterable[str]) -> bool:
            return any(fnmatch.fnmatchcase(metric, p) for p in patterns)
        return matches(self.metrics) and not matches([*self.ignore, *ALWAYS_IGNORED])


def _patterns(table: Table, name: str, default: list[str]) -> list[str]:
    return table.get(name, "strings", default, check=lambda v: all(v),
                     expected="a list of names or patterns (* and ? as wildcards)")


def _bands(table: Table, name: str, keys: dict[str, str], known: list[str] | None) -> list[tuple[str, Band]]:
    section = table.get(name, "table", None, expected=f"a table of pattern = {{ {', '.join(keys)} }}")
    if section is None:
        return []
    bands = []
    for pattern in section.data:
        entry = section.get(pattern, "table", expected=f"a table {{ {', '.join(keys)} }}")
        if known is not None and not any(fnmatch.fnmatchcase(s, pattern) for s in known):
            raise SuiteError(f"{table.path}: key '{section.key(pattern)}': matches none of the suite's signals "
                             f"({', '.join(known)})")
        values = {key: entry.get(key, "number", 0.0, check=lambda v: v >= 0,
                                 expected=f"a number >= 0 ({meaning})") for key, meaning in keys.items()}
        entry.finish()
        bands.append((pattern, Band(**values)))
    section.finish()
    return bands


def load_suite(path: Path | str) -> Suite:
    """Read and check a suite file: every key, every glob matching at least one scenario file."""
    path = Path(path).resolve()
    try:
        return _load_suite(path)
    except SuiteError:
        raise
    except ScenarioError as error:  # a key the file's Table refused
        raise SuiteError(str(error)) from error


def _load_suite(path: Path) -> Suite:
    root = Table(read_toml_file(path, SuiteError), path)
    name = root.get("name", "string", path.stem, expected="the suite's name in reports (default: the file's)")
    globs = _patterns(root, "scenarios", [])
    if not globs:
        raise SuiteError(f"{path}: key 'scenarios': expected a list of scenario files or globs, found none")
    cases: dict[str, Path] = {}
    for pattern in globs:
        found = sorted(Path(p).resolve() for p in glob.glob(str(path.parent / pattern), recursive=True))
        found = [p for p in found if p.is_file() and p.suffix == ".toml"]
        if not found:
            raise SuiteError(f"{path}: key 'scenarios': '{pattern}' matches no scenario file (.toml) "
                             f"under {path.parent}")
        for scenario in found:
            # its path from the suite's folder, without the way up: `../battery/launch_wot.toml`
            # is the case `battery/launch_wot`
            parts = Path(relative_path(scenario, path.parent)).with_suffix("").parts
            case = "/".join(part for part in parts if part != "..")
            if cases.setdefault(case, scenario) != scenario:
                raise SuiteError(f"{path}: key 'scenarios': {cases[case]} and {scenario} are both the case "
                                 f"'{case}'; move one or list them from one folder")
    signals = _patterns(root, "signals", list(DEFAULT_SIGNALS))
    for signal in signals:
        if signal not in MODEL_SIGNALS:
            hint = nearest_name(signal, MODEL_SIGNALS)
            raise SuiteError(f"{path}: key 'signals': '{signal}' is not a signal of the runs"
                             + (f" (did you mean '{hint}'?)" if hint else ""))
    metrics = _patterns(root, "metrics", ["*"])
    ignore = _patterns(root, "ignore", [])
    bands = root.get("bands", "table", None, expected="a table with [bands.metrics] and [bands.signals]")
    metric_bands = _bands(bands, "metrics", METRIC_BAND_KEYS, None) if bands else []
    signal_bands = _bands(bands, "signals", SIGNAL_BAND_KEYS, signals) if bands else []
    if bands:
        bands.finish()
    fmu_name = root.get("fmu", "string", None, expected="a plant FMU file (.fmu) that offers the contract "
                        "(default: the project's FMU for each car's gearbox)")
    fmu = (path.parent / fmu_name).resolve() if fmu_name is not None else None
    if fmu is not None and (fmu.suffix != ".fmu" or not fmu.is_file()):
        raise SuiteError(f"{path}: key 'fmu': expected an existing FMU file (.fmu), found '{fmu_name}'")
    require = root.get("require_same", "strings", [], check=lambda v: all(x in PROVENANCE for x in v),
                       expected=f"a list of {', '.join(PROVENANCE)}")
    alignment = None
    rule = root.get("align", "table", None, expected="a table { signal, value }: each run moved in time so that "
                    "the signal first crosses the value when it does in its baseline")
    if rule is not None:
        signal = rule.get("signal", "string", check=lambda v: v in signals,
                          expected=f"one of the suite's signals ({', '.join(signals)})")
        alignment = (signal, rule.get("value", "number"))
        rule.finish()
    root.finish()
    return Suite(path, name, cases, signals, metrics, ignore, metric_bands, signal_bands, fmu, require, alignment)


def relative_path(path: Path, folder: Path) -> str:
    """`path` from `folder` (with .. where it is not inside it)."""
    return os.path.relpath(path, folder)
