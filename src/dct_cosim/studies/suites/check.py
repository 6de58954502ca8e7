"""A suite's check: each case's run against its baseline, value by value within the suite's
bands, and a verdict per case (passed, failed naming the value, the band and the worst sample's
time, or error: could not run, no baseline, a baseline made otherwise than `require_same` asks)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dct_cosim.analysis.compare import CompareError, Trace, align
from dct_cosim.studies.suites.file import PROVENANCE, Suite
from dct_cosim.studies.suites.runs import Baseline, CaseRun, read_baselines, run_cases

SHOWN = 12                        # values a case's message lists at most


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
            allowed = float(band.allowed(float(a)))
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
        allowed = np.broadcast_to(band.allowed(a), a.shape)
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
