"""CI comparison suites: a team's scenarios held to stored baselines, case by case.

A suite file (TOML) names the scenarios (globs relative to the file), the signals and metrics to
hold, and their tolerance bands:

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

`write_baselines` runs a suite and stores, per case, its metrics and signals and what made them
(the dct-cosim version and a digest of its code, the FMU's digest, the digests of the files the
scenario reads); `check_suite` runs it again and compares each case with its baseline: each is
`passed`, `failed` (outside a band, naming the value, the band and the worst sample's time) or
`error` (could not run, no baseline, or a baseline made otherwise than `require_same` asks).
"""

from __future__ import annotations

import fnmatch
import glob
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from dct_cosim.compare import DEFAULT_SIGNALS, MODEL_SIGNALS, CompareError, Trace, align
from dct_cosim.contract import nearest_name
from dct_cosim.files import ScenarioError, Table, finite_json, read_toml_file, write_atomic
from dct_cosim.folders import FolderKind, atomic_folder, check_owned_folder

FORMAT = 1                        # of a baseline folder
BASELINE_FILE = "baseline.json"   # a baseline folder's index and marker
ALWAYS_IGNORED = ("wall_s",)      # metrics that differ from run to run of the same inputs
PROVENANCE = ("dct_cosim", "fmu", "files")  # what require_same may name
SIGNAL_BAND_KEYS = {"abs": "in the signal's unit", "rel": "a fraction of the baseline's value at the sample",
                    "range": "a fraction of the baseline signal's range"}
METRIC_BAND_KEYS = {"abs": "in the metric's unit", "rel": "a fraction of the baseline's value"}
SHOWN = 12                        # values a case's message lists at most


class SuiteError(ScenarioError):
    """A suite file or a baseline folder is malformed."""


@dataclass(frozen=True)
class Band:
    """A tolerance: |run - baseline| <= abs + rel * |baseline| + range * (the baseline signal's range)."""

    abs: float = 0.0
    rel: float = 0.0
    range: float = 0.0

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
            parts = Path(_relative(scenario, path.parent)).with_suffix("").parts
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


def _relative(path: Path, folder: Path) -> str:
    return os.path.relpath(path, folder)


# -- one case, in whichever process runs it -----------------------------------------------------------

@dataclass
class CaseRun:
    """What a case's run gave: its status, metrics (as metrics.json holds them) and signals, and
    what made it; `problem` says why there is nothing (the scenario or the FMU could not be used)."""

    status: str
    error: str
    metrics: dict
    time: np.ndarray
    signals: dict[str, np.ndarray]
    provenance: dict
    wall_s: float
    problem: str | None = None


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def code_identity() -> dict[str, str]:
    """The dct-cosim that makes a run: its version and a digest of its Python code (two installs of
    one version with other code are two dct-cosims)."""
    from dct_cosim import __version__

    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode() + b"\0" + source.read_bytes())
    return {"version": __version__, "code_sha256": digest.hexdigest()}


def scenario_files(scenario: Any) -> list[Path]:
    """The files a scenario reads: itself, its vehicle, its calibration, its cycle."""
    files = [scenario.path, scenario.vehicle.path, scenario.calibration_path]
    if scenario.cycle is not None:
        files.append(scenario.cycle.path)
    return list(dict.fromkeys(Path(f).resolve() for f in files))


def lost_case(why: str) -> CaseRun:
    return CaseRun("failed", why, {}, np.zeros(0), {}, {}, 0.0, problem=why)


def run_case(scenario_path: str, signals: list[str], fmu_path: str | None, folder: str) -> CaseRun:
    """Run one case; never raises: a case that cannot run says why in `problem`."""
    from dct_cosim.build import build_fmu
    from dct_cosim.executors import worker_plant
    from dct_cosim.master import run
    from dct_cosim.metrics import compute_metrics
    from dct_cosim.scenario import load_scenario

    start = time.perf_counter()
    try:
        scenario = load_scenario(scenario_path)
        model = scenario.vehicle.gearbox.model
        fmu = Path(fmu_path) if fmu_path else build_fmu(model)
        result = run(scenario, plant=worker_plant(model, fmu_path), progress=False)
        # as metrics.json holds them: what is compared with a stored baseline went through JSON too
        metrics = json.loads(json.dumps(finite_json(compute_metrics(result)), default=float))
        provenance = {"dct_cosim": code_identity(), "fmu": {"name": fmu.name, "sha256": _digest(fmu)},
                      "files": {_relative(f, Path(folder)): _digest(f) for f in scenario_files(scenario)}}
        return CaseRun(result.status, result.error or "", metrics, np.array(result.time),
                       {name: np.array(result.signal(name)) for name in signals}, provenance,
                       time.perf_counter() - start)
    except Exception as error:  # the case is an error of the check, the others go on
        return CaseRun("failed", "", {}, np.zeros(0), {}, {}, time.perf_counter() - start,
                       problem=f"{type(error).__name__}: {error}")


def run_cases(suite: Suite, workers: int | None = None, scheduler: Any = None,
              progress: bool = True) -> dict[str, CaseRun]:
    """Every case of the suite, on local workers or a Dask cluster."""
    from dct_cosim.executors import Executor

    fmu = str(suite.fmu) if suite.fmu else None
    jobs = [(name, (str(path), suite.signals, fmu, str(suite.path.parent))) for name, path in suite.cases.items()]
    runs: dict[str, CaseRun] = {}
    with Executor(workers, scheduler) as executor:
        for name, case in executor.each(run_case, jobs, lost_case):
            runs[name] = case
            if progress:
                print(f"  [{len(runs)}/{len(jobs)}] {name}: {case.problem or case.status} ({case.wall_s:.1f} s)",
                      file=sys.stderr, flush=True)
    return {name: runs[name] for name in suite.cases}


# -- baselines --------------------------------------------------------------------------------------

def _is_baseline(folder: Path) -> bool:
    return (folder / BASELINE_FILE).is_file()


BASELINE_FOLDER = FolderKind(
    lambda out: check_owned_folder(out, "baselines", {BASELINE_FILE, "cases"}, _is_baseline, "--out "),
    frozenset({BASELINE_FILE, "cases"}), BASELINE_FILE)


def write_baselines(suite: Suite, runs: dict[str, CaseRun], out_dir: Path | str) -> Path:
    """Store each case's metrics and signals and what made them, as one folder (written whole:
    an earlier baseline there is replaced only once the new one is complete)."""
    cases = {}
    with atomic_folder(out_dir, BASELINE_FOLDER) as work:
        for index, (name, case) in enumerate(runs.items()):
            folder = f"cases/{index:03d}_{Path(name).name}"
            (work / folder).mkdir(parents=True)
            write_atomic(work / folder / "metrics.json", (json.dumps(case.metrics, indent=1) + "\n").encode())
            arrays: dict[str, Any] = {"time": case.time, **case.signals}
            with open(work / folder / "signals.npz", "wb") as stream:
                np.savez_compressed(stream, **arrays)
            cases[name] = {"folder": folder, "scenario": _relative(suite.cases[name], suite.path.parent),
                           "status": case.status, "error": case.error, "wall_s": round(case.wall_s, 3),
                           "provenance": case.provenance}
        index_data = {"format": FORMAT, "suite": suite.name, "suite_file": suite.path.name,
                      "made": datetime.now(UTC).isoformat(timespec="seconds"),
                      "signals": suite.signals, "cases": cases}
        write_atomic(work / BASELINE_FILE, (json.dumps(index_data, indent=1) + "\n").encode())
    return Path(out_dir)


@dataclass
class Baseline:
    """One case's stored baseline."""

    status: str
    error: str
    metrics: dict
    trace: Trace
    provenance: dict


def read_baselines(folder: Path | str) -> tuple[dict, dict[str, Baseline]]:
    """A baseline folder's index and its cases."""
    folder = Path(folder)
    index_path = folder / BASELINE_FILE
    if not index_path.is_file():
        raise SuiteError(f"--baselines {folder}: no {BASELINE_FILE} (make them with: dct-cosim baseline SUITE "
                         f"--out {folder})")
    try:
        index = json.loads(index_path.read_text())
        if index.get("format") != FORMAT:
            raise SuiteError(f"{index_path}: baseline format {index.get('format')!r}, this dct-cosim reads {FORMAT}")
        cases = {}
        for name, entry in index["cases"].items():
            case = folder / entry["folder"]
            with np.load(case / "signals.npz") as data:
                signals = {key: np.array(data[key]) for key in data.files if key != "time"}
                trace = Trace(f"baseline {name}", np.array(data["time"]), signals)
            cases[name] = Baseline(entry["status"], entry.get("error", ""),
                                   json.loads((case / "metrics.json").read_text()), trace, entry["provenance"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise SuiteError(f"--baselines {folder}: not a readable baseline folder ({type(error).__name__}: "
                         f"{error})") from error
    return index, cases


# -- comparing a case with its baseline ---------------------------------------------------------------

@dataclass
class Finding:
    """One value of a case outside its band (or moved within it): where, how far, against what."""

    kind: str                 # metric, signal, status, provenance, missing
    name: str
    baseline: Any
    value: Any
    difference: float         # |run - baseline| (signals: at the worst sample)
    allowed: float            # the band there
    band: str
    at_s: float | None = None  # a signal's worst sample
    outside: bool = True

    @property
    def ratio(self) -> float:
        """How much of the band the difference takes (above 1: outside)."""
        if self.allowed > 0:
            return self.difference / self.allowed
        return math.inf if self.difference > 0 else 0.0

    def message(self) -> str:
        if self.kind == "missing":
            return f"{self.name}: {self.value}"
        if self.kind in ("status", "provenance") or isinstance(self.baseline, (str, bool)) or self.baseline is None \
                or self.value is None:
            return f"{self.name}: {self.value!r} against {self.baseline!r} in the baseline"
        where = f" at t = {self.at_s:.3f} s" if self.at_s is not None else ""
        relative = f" ({100 * (self.value - self.baseline) / abs(self.baseline):+.2f} %)" if self.baseline else ""
        return (f"{self.name}: {self.value:.6g} against {self.baseline:.6g} in the baseline{where}{relative}, "
                f"off by {self.difference:.3g} where the band ({self.band}) allows {self.allowed:.3g}")


@dataclass
class CaseVerdict:
    """A case's outcome: passed, failed (outside a band) or error (could not be compared)."""

    name: str
    outcome: str
    message: str
    findings: list[Finding] = field(default_factory=list)   # outside first, then moved within the band
    wall_s: float = 0.0
    provenance_notes: list[str] = field(default_factory=list)


def flat_metrics(metrics: dict | list, prefix: str = "") -> dict[str, Any]:
    """metrics.json's leaves by dotted path (`shifts.0.peak_jerk_mps3`)."""
    flat: dict[str, Any] = {}
    items = metrics.items() if isinstance(metrics, dict) else enumerate(metrics)
    for key, value in items:
        name = f"{prefix}{key}"
        if isinstance(value, (dict, list)) and value:
            flat.update(flat_metrics(value, f"{name}."))
        elif not isinstance(value, (dict, list)):
            flat[name] = value
    return flat


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def compare_metrics(suite: Suite, baseline: dict, run: dict) -> list[Finding]:
    """Each held metric of the run against the baseline's; absent on one side is a finding too."""
    old, new = flat_metrics(baseline), flat_metrics(run)
    findings = []
    for name in sorted(set(old) | set(new), key=lambda n: (n not in old or n not in new, n)):
        if not suite.holds(name):
            continue
        if name not in old or name not in new:
            side = "the baseline" if name not in old else "this run"
            findings.append(Finding("missing", name, old.get(name), f"absent from {side}", math.inf, 0.0, ""))
            continue
        a, b = old[name], new[name]
        band = suite.metric_band(name)
        if _numeric(a) and _numeric(b):
            difference = abs(float(b) - float(a))
            allowed = band.abs + band.rel * abs(float(a))
            if difference > 0:
                findings.append(Finding("metric", name, a, b, difference, allowed, band.text(),
                                        outside=difference > allowed))
        elif a != b:
            findings.append(Finding("metric", name, a, b, math.inf, 0.0, "equal"))
    return findings


def aligned(suite: Suite, baseline: Trace, run: Trace) -> Trace:
    """The run moved in time onto its baseline by the suite's align rule (if it has one)."""
    return align(baseline, run, *suite.align) if suite.align is not None else run


def compare_signals(suite: Suite, baseline: Trace, run: Trace) -> list[Finding]:
    """Each held signal of the run, on the baseline's samples, against its band at every sample."""
    run = aligned(suite, baseline, run)
    findings = []
    end_old, end_new = float(baseline.time[-1]), float(run.time[-1])
    step = float(np.median(np.diff(baseline.time))) if len(baseline.time) > 1 else 0.0
    if abs(end_new - end_old) > 0.5 * step:
        findings.append(Finding("signal", "time", end_old, end_new, abs(end_new - end_old), 0.5 * step,
                                "half a sample", outside=True))
    same_grid = len(run.time) == len(baseline.time) and np.array_equal(run.time, baseline.time)
    window = slice(None) if same_grid else (baseline.time >= run.time[0]) & (baseline.time <= run.time[-1])
    times = baseline.time[window]
    for name in suite.signals:
        if name not in baseline.signals or name not in run.signals:
            side = "the baseline" if name not in baseline.signals else "this run"
            findings.append(Finding("missing", f"signal {name}", None, f"absent from {side}", math.inf, 0.0, ""))
            continue
        a = baseline.signals[name][window]
        b = run.signals[name] if same_grid else np.interp(times, run.time, run.signals[name])
        band = suite.signal_band(name)
        allowed = band.abs + band.rel * np.abs(a) + band.range * (float(np.ptp(a)) if len(a) else 0.0)
        error = np.abs(b - a)
        if not len(error) or not np.any(error > 0) and np.array_equal(np.isnan(a), np.isnan(b)):
            continue
        excess = np.where(np.isnan(error), np.inf, error - allowed)
        worst = int(np.argmax(excess))
        findings.append(Finding("signal", name, float(a[worst]), float(b[worst]), float(error[worst]),
                                float(allowed[worst]), band.text(), float(times[worst]),
                                outside=bool(excess[worst] > 0)))
    return findings


def _provenance_notes(suite: Suite, old: dict, new: dict) -> tuple[list[str], list[str]]:
    """What made the baseline and the run differently: (notes, those require_same makes errors)."""
    notes, required = [], []
    for what in PROVENANCE:
        a, b = old.get(what), new.get(what)
        if a == b:
            continue
        if what == "files":
            changed = sorted(f for f in set(a or {}) | set(b or {}) if (a or {}).get(f) != (b or {}).get(f))
            text = f"files changed since the baseline: {', '.join(changed)}"
        elif what == "fmu":
            text = f"the baseline was made with another FMU ({(a or {}).get('sha256', '?')[:12]} against " \
                   f"{(b or {}).get('sha256', '?')[:12]} now)"
        else:
            text = f"the baseline was made by another dct-cosim ({(a or {}).get('version')}, code " \
                   f"{(a or {}).get('code_sha256', '?')[:12]}; now {(b or {}).get('version')}, code " \
                   f"{(b or {}).get('code_sha256', '?')[:12]})"
        notes.append(text)
        if what in suite.require_same:
            required.append(text)
    return notes, required


def judge_case(suite: Suite, name: str, run: CaseRun, baseline: Baseline | None) -> CaseVerdict:
    """A case's verdict: error when it cannot be compared, failed when a value is outside its band."""
    if run.problem is not None:
        return CaseVerdict(name, "error", f"could not run: {run.problem}", wall_s=run.wall_s)
    if baseline is None:
        return CaseVerdict(name, "error", "no baseline for this case (make them again: dct-cosim baseline)",
                           wall_s=run.wall_s)
    notes, required = _provenance_notes(suite, baseline.provenance, run.provenance)
    if required:
        return CaseVerdict(name, "error", f"require_same: {required[0]}", wall_s=run.wall_s,
                           provenance_notes=notes)
    findings = []
    if run.status != baseline.status:
        findings.append(Finding("status", "status", baseline.status, run.status, math.inf, 0.0, "equal"))
    findings += compare_metrics(suite, baseline.metrics, run.metrics)
    trace = Trace(f"run {name}", run.time, run.signals)
    if len(trace.time) > 1 and len(baseline.trace.time) > 1:
        try:
            findings += compare_signals(suite, baseline.trace, trace)
        except CompareError as error:  # the suite's align rule finds no crossing in this case
            return CaseVerdict(name, "error", str(error), wall_s=run.wall_s, provenance_notes=notes)
    findings.sort(key=lambda f: (not f.outside, -f.ratio))
    outside = [f for f in findings if f.outside]
    if outside:
        more = f" (and {len(outside) - 1} more)" if len(outside) > 1 else ""
        why = f"; the run: {run.error}" if run.status != baseline.status and run.error else ""
        return CaseVerdict(name, "failed", outside[0].message() + more + why, findings, run.wall_s, notes)
    moved = f"{len(findings)} values moved within their bands" if findings else "identical to the baseline"
    return CaseVerdict(name, "passed", moved, findings, run.wall_s, notes)


@dataclass
class CheckReport:
    """A suite's check: every case's verdict, and what the exit code says."""

    suite: Suite
    baselines: Path
    baseline_index: dict
    verdicts: list[CaseVerdict]
    runs: dict[str, CaseRun]
    baseline_cases: dict[str, Baseline]
    wall_s: float

    def count(self, outcome: str) -> int:
        return sum(v.outcome == outcome for v in self.verdicts)

    @property
    def exit_code(self) -> int:
        """0: every case within its bands; 1: some outside; 2: some could not be run or compared."""
        return 2 if self.count("error") else 1 if self.count("failed") else 0


def check_suite(suite: Suite, baselines: Path | str, workers: int | None = None, scheduler: Any = None,
                progress: bool = True) -> CheckReport:
    """Run the suite and judge each case against its stored baseline."""
    start = time.perf_counter()
    index, stored = read_baselines(baselines)
    runs = run_cases(suite, workers, scheduler, progress)
    verdicts = [judge_case(suite, name, run, stored.get(name)) for name, run in runs.items()]
    for name in sorted(set(stored) - set(runs)):  # a case gone from the suite is said, not silently dropped
        verdicts.append(CaseVerdict(name, "error", "in the baselines but no longer in the suite (its scenario "
                                    "was removed or renamed: make the baselines again)"))
    return CheckReport(suite, Path(baselines), index, verdicts, runs, stored, time.perf_counter() - start)
