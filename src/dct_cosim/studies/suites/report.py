"""A suite check's report in the forms CI systems show: JUnit XML (one test case per scenario),
and a report folder with a Markdown and an HTML page (the cases, the values that moved, where
the baselines came from) and an overlay plot of every case outside its bands."""

from __future__ import annotations

import html
import socket
import xml.etree.ElementTree as ElementTree
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from dct_cosim.analysis.compare import Trace
from dct_cosim.figures import figure_png, pyplot
from dct_cosim.files import write_atomic
from dct_cosim.folders import FolderKind, atomic_folder, check_owned_folder
from dct_cosim.studies.suites.check import SHOWN, CaseVerdict, CheckReport, Finding, aligned

REPORT_PAGE = "report.md"  # a report folder's marker
REPORT_FILES = frozenset({REPORT_PAGE, "report.html", "plots"})
REPORT_FOLDER = FolderKind(
    lambda out: check_owned_folder(out, "a check's report", REPORT_FILES, lambda f: (f / REPORT_PAGE).is_file(),
                                   "--report "),
    REPORT_FILES, REPORT_PAGE)
OUTCOME_WORDS = {"passed": "within its bands", "failed": "OUTSIDE its bands", "error": "ERROR: not compared"}


def junit_xml(report: CheckReport) -> bytes:
    """The JUnit XML CI servers read (the Jenkins/Surefire schema): a test suite of one test case per
    scenario, a failure for a case outside its bands, an error for one that could not be compared."""
    suite = report.suite
    root = ElementTree.Element("testsuites", name="dct-cosim check", tests=str(len(report.verdicts)),
                               failures=str(report.count("failed")), errors=str(report.count("error")),
                               time=f"{report.wall_s:.3f}")
    element = ElementTree.SubElement(
        root, "testsuite", name=suite.name, tests=str(len(report.verdicts)), failures=str(report.count("failed")),
        errors=str(report.count("error")), skipped="0", time=f"{report.wall_s:.3f}",
        timestamp=datetime.now(UTC).isoformat(timespec="seconds"), hostname=socket.gethostname(),
        file=str(suite.path))
    properties = ElementTree.SubElement(element, "properties")
    for name, value in (("suite_file", str(suite.path)), ("baselines", str(report.baselines)),
                        ("baselines_made", str(report.baseline_index.get("made", "")))):
        ElementTree.SubElement(properties, "property", name=name, value=value)
    for verdict in report.verdicts:
        case = ElementTree.SubElement(element, "testcase", name=verdict.name, classname=_classname(suite.name),
                                      time=f"{verdict.wall_s:.3f}")
        if verdict.outcome != "passed":
            tag, kind = ("failure", "outside-band") if verdict.outcome == "failed" else ("error", "not-compared")
            detail = ElementTree.SubElement(case, tag, type=kind, message=verdict.message)
            detail.text = "\n".join(_finding_lines(verdict)) or verdict.message
        if verdict.provenance_notes:
            ElementTree.SubElement(case, "system-out").text = "\n".join(verdict.provenance_notes)
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"


def _classname(name: str) -> str:
    """A suite name as a JUnit class name (CI servers split class names at dots into packages)."""
    return "dct_cosim." + "".join(c if c.isalnum() or c == "_" else "_" for c in name)


def _finding_lines(verdict: CaseVerdict, limit: int = SHOWN) -> list[str]:
    outside = [f for f in verdict.findings if f.outside]
    lines = [f"outside: {f.message()}" for f in outside[:limit]]
    if len(outside) > limit:
        lines.append(f"... and {len(outside) - limit} more outside")
    return lines


def _table(rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(rows[0]) + " |", "|" + " --- |" * len(rows[0])]
    return lines + ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows[1:]]


def _finding_row(finding: Finding) -> list[str]:
    def number(value: object) -> str:
        return f"{value:.6g}" if isinstance(value, float) else str(value)
    at = f"{finding.at_s:.3f}" if finding.at_s is not None else ""
    share = "" if finding.ratio == float("inf") else f"{100 * finding.ratio:.0f} %"
    return [f"`{finding.name}`", number(finding.baseline), number(finding.value), f"{finding.difference:.3g}",
            finding.band, share, at]


FINDING_COLUMNS = ["value", "baseline", "this run", "difference", "band", "of the band", "worst at [s]"]


def _summary(report: CheckReport) -> tuple[str, list[str]]:
    suite, index = report.suite, report.baseline_index
    verdict = {0: "every case within its bands", 1: "some cases outside their bands",
               2: "some cases could not be compared"}[report.exit_code]
    lines = [f"Suite `{suite.path}`: {len(report.verdicts)} cases, {report.count('passed')} passed, "
             f"{report.count('failed')} outside their bands, {report.count('error')} errors "
             f"(exit {report.exit_code}: {verdict}), {report.wall_s:.1f} s.",
             f"Baselines `{report.baselines}`, made {index.get('made', '?')}."]
    notes = sorted({note for v in report.verdicts for note in v.provenance_notes})
    if notes:
        lines.append("Made otherwise than this run (" + ("required to match: " + ", ".join(suite.require_same)
                                                          if suite.require_same else "not required to match") + "):")
        lines += [f"- {note}" for note in notes]
    return verdict, lines


def markdown(report: CheckReport, plots: dict[str, str]) -> str:
    """The report page in Markdown: the summary, a table of the cases, then each case that moved."""
    _, summary = _summary(report)
    lines = [f"# dct-cosim check: {report.suite.name}", "", *summary, ""]
    rows = [["case", "outcome", "why", "time [s]"]]
    rows += [[f"`{v.name}`", OUTCOME_WORDS[v.outcome], v.message, f"{v.wall_s:.1f}"] for v in report.verdicts]
    lines += _table(rows)
    for verdict in report.verdicts:
        if not verdict.findings and verdict.outcome == "passed":
            continue
        lines += ["", f"## `{verdict.name}`: {OUTCOME_WORDS[verdict.outcome]}", "", verdict.message, ""]
        if verdict.findings:
            lines += _table([FINDING_COLUMNS, *(_finding_row(f) for f in verdict.findings[:3 * SHOWN])])
            if len(verdict.findings) > 3 * SHOWN:
                lines.append(f"\n... and {len(verdict.findings) - 3 * SHOWN} more values moved")
        if verdict.name in plots:
            lines += ["", f"![{verdict.name}]({plots[verdict.name]})"]
    return "\n".join(lines) + "\n"


def html_page(report: CheckReport, plots: dict[str, str]) -> str:
    """The same report as one HTML page (no scripts, no external styles)."""
    def escape(text: object) -> str:
        return html.escape(str(text))

    def table(rows: list[list[str]], classes: list[str] | None = None) -> str:
        head = "".join(f"<th>{escape(c)}</th>" for c in rows[0])
        body = "".join(f'<tr class="{(classes or [""] * len(rows))[i]}">' + "".join(
            f"<td>{escape(c).strip('`')}</td>" for c in row) + "</tr>" for i, row in enumerate(rows[1:]))
        return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"

    verdict_text, summary = _summary(report)
    parts = [f"<h1>dct-cosim check: {escape(report.suite.name)}</h1>",
             *(f"<p>{escape(line)}</p>" for line in summary)]
    rows = [["case", "outcome", "why", "time [s]"]]
    rows += [[v.name, OUTCOME_WORDS[v.outcome], v.message, f"{v.wall_s:.1f}"] for v in report.verdicts]
    parts.append(table(rows, [v.outcome for v in report.verdicts]))
    for verdict in report.verdicts:
        if not verdict.findings and verdict.outcome == "passed":
            continue
        parts += [f'<h2 id="{escape(verdict.name)}">{escape(verdict.name)}: {escape(OUTCOME_WORDS[verdict.outcome])}'
                  f"</h2>", f"<p>{escape(verdict.message)}</p>"]
        if verdict.findings:
            shown = verdict.findings[:3 * SHOWN]
            parts.append(table([FINDING_COLUMNS, *(_finding_row(f) for f in shown)],
                               ["failed" if f.outside else "" for f in shown]))
        if verdict.name in plots:
            parts.append(f'<p><img src="{escape(plots[verdict.name])}" alt="{escape(verdict.name)}"></p>')
    style = ("body{font-family:sans-serif;max-width:80em;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}tr.failed td{background:#fdd}"
             "tr.error td{background:#fec}img{max-width:100%}")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>dct-cosim check: '
            f"{escape(report.suite.name)} ({escape(verdict_text)})</title><style>{style}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")


def overlay_plot(report: CheckReport, verdict: CaseVerdict) -> bytes:
    """A row per held signal: the baseline's and this run's overlaid (left), and this run's
    difference from the baseline within the band (right), the worst sample marked."""
    baseline = report.baseline_cases[verdict.name].trace
    case = report.runs[verdict.name]
    run = aligned(report.suite, baseline, Trace(verdict.name, case.time, case.signals))
    names = [n for n in report.suite.signals if n in baseline.signals and n in run.signals]
    plt = pyplot()
    figure, axes = plt.subplots(len(names), 2, figsize=(12, 2.0 * len(names)), sharex=True, squeeze=False)
    worst = {f.name: f for f in verdict.findings if f.kind == "signal"}
    for (left, right), name in zip(axes, names, strict=True):
        a = baseline.signals[name]
        band = report.suite.signal_band(name)
        allowed = band.allowed(a)
        left.plot(baseline.time, a, lw=1.0, label="baseline")
        left.plot(run.time, run.signals[name], "--", lw=1.0, label="this run")
        left.set_title(name, fontsize=9)
        left.legend(fontsize=7, loc="best")
        right.fill_between(baseline.time, -allowed, allowed, color="0.85", lw=0, label="band")
        right.plot(baseline.time, np.interp(baseline.time, run.time, run.signals[name]) - a, lw=0.8, color="C3",
                   label="this run - baseline")
        finding = worst.get(name)
        title = f"{name}: difference ({band.text()})"
        if finding is not None and finding.at_s is not None:
            for axis in (left, right):
                axis.axvline(finding.at_s, color="red", lw=0.6)
            title = (f"{name}: worst {finding.difference:.3g} at {finding.at_s:.3f} s, band {finding.allowed:.3g} "
                     f"({'OUTSIDE' if finding.outside else 'within'})")
        right.set_title(title, fontsize=9)
        right.legend(fontsize=7, loc="best")
        for axis in (left, right):
            axis.grid(True, lw=0.3)
    for axis in axes[-1]:
        axis.set_xlabel("time [s]")
    figure.suptitle(f"{verdict.name}: {OUTCOME_WORDS[verdict.outcome]}", fontsize=10)
    figure.tight_layout()
    return figure_png(figure)


def write_report(report: CheckReport, out_dir: Path | str) -> Path:
    """report.md, report.html and plots/<case>.png for every case outside its bands, as one folder."""
    with atomic_folder(out_dir, REPORT_FOLDER) as work:
        plots = {}
        for number, verdict in enumerate(report.verdicts):
            if verdict.outcome == "failed" and verdict.name in report.baseline_cases and report.suite.signals:
                name = f"plots/{number:03d}_{Path(verdict.name).name}.png"
                write_atomic(work / name, overlay_plot(report, verdict))
                plots[verdict.name] = name
        write_atomic(work / "report.html", html_page(report, plots).encode())
        write_atomic(work / REPORT_PAGE, markdown(report, plots).encode())
    return Path(out_dir)


def write_junit(report: CheckReport, path: Path | str) -> None:
    write_atomic(Path(path), junit_xml(report))
