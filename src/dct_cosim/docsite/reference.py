"""The reference pages made from the code and the README so that they cannot drift from them:
the file formats from what the loaders ask of every bundled file (`Table.readings`), the Modelica
library from its classes' description strings and Documentation annotations, the first page from
the README.

`python -m dct_cosim.docsite.reference DIR` writes `formats.md` and `modelica.md` into DIR; the
site's mkdocs hook (`docsite/hook.py`) writes them into `docs/reference` before every build.
"""

from __future__ import annotations

import dataclasses
import html
import re
import sys
from pathlib import Path

from dct_cosim.files import KeyRead, Table
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import MODELICA_DIR, SCENARIO_DIR, bundled_scenarios
from dct_cosim.studies.suites.file import load_suite

ROLES = ("scenario", "vehicle", "calibration", "suite")
KINDS = {"number": "number", "integer": "integer", "string": "string", "boolean": "boolean", "table": "table",
         "numbers": "list of numbers", "pairs": "list of [x, y] pairs",
         "tables": "array of tables", "strings": "list of strings"}


def _role(path: Path) -> str:
    folder = path.parent.name
    return {"vehicles": "vehicle", "calibration": "calibration", "suites": "suite"}.get(folder, "scenario")


def reference_key(key: str) -> str:
    """A key of a file as the reference lists it: list items as [], the FMU's parameters of a
    vehicle's [plant] and a suite's bands by what they stand for."""
    key = re.sub(r"\[\d+\]", "[]", key)
    if key.startswith("plant."):  # the FMU's parameters, by their names
        return "plant.<parameter>"
    # a suite's bands by their name patterns (which may hold dots themselves)
    return re.sub(r"^bands\.(metrics|signals)\..+?(\.(abs|rel|range))?$", r"bands.\1.<pattern>\2", key)


def key_readings() -> dict[str, list[KeyRead]]:
    """What the loaders ask of the bundled files, by role, each key once (list items as [])."""
    Table.readings = []
    try:
        for path in bundled_scenarios():
            load_scenario(path)
        for path in sorted((SCENARIO_DIR / "suites").glob("*.toml")):
            load_suite(path)
        readings = Table.readings
    finally:
        Table.readings = None
    by_role: dict[str, dict[str, KeyRead]] = {role: {} for role in ROLES}
    for reading in readings:
        key = reference_key(reading.key)
        by_role[_role(reading.path)].setdefault(key, dataclasses.replace(reading, key=key))
    return {role: list(keys.values()) for role, keys in by_role.items()}


def _default(reading: KeyRead) -> str:
    if reading.default is ...:
        return "required"
    if reading.default is None:
        return "optional"
    return f"`{reading.default!r}`"


def formats_page() -> str:
    """Markdown: every key of scenario, vehicle and calibration files, its type, default and what it must be."""
    lines = ["# File formats", "",
             "Generated from what the loaders ask of every bundled file (`dct_cosim.docsite`): a key a loader",
             "accepts is listed here, with the type it checks, its default and what it expects (ranges and",
             "units as the error messages state them). Paths inside a file are relative to that file;",
             "list items are written `name[]`.", ""]
    titles = {"scenario": "Scenario files (`scenarios/*.toml`)",
              "vehicle": "Vehicle files (`scenarios/vehicles/*.toml`)",
              "calibration": "Calibration files (`scenarios/calibration/*.toml`)",
              "suite": "Suite files of `dct-cosim baseline` and `check` (`scenarios/suites/*.toml`, "
                       "[CI runs](../ci.md))"}
    for role, readings in key_readings().items():
        lines += [f"## {titles[role]}", "", "| key | type | default | expected |", "|---|---|---|---|"]
        for reading in readings:
            expected = reading.expected.replace("|", "\\|")
            lines.append(f"| `{reading.key}` | {KINDS.get(reading.kind, reading.kind)} | {_default(reading)} "
                         f"| {expected} |")
        if role == "vehicle":
            lines += ["", "The `[plant]` table holds the Driveline FMU's parameters by their Modelica names "
                          "(`\"vehicle.m\" = 1400.0`; arrays and tables as TOML lists); a name the FMU does not "
                          "have as a tunable parameter is refused before a run."]
        lines.append("")
    lines += _declared_sections()
    return "\n".join(lines)


def _declared_sections() -> list[str]:
    """The files whose keys their modules declare as tables of descriptions (sweeps, calibration
    problems, targets, mapping and tolerance files)."""
    from dct_cosim.analysis.compare import BAND_KEYS, MAPPING_KEYS
    from dct_cosim.studies.calibrate import LIMITS, PROBLEM_KEYS
    from dct_cosim.studies.sweep import SWEEP_KEYS
    from dct_cosim.studies.targets import TARGET_KEYS

    sections = [("Sweep files (`scenarios/sweeps/*.toml`)", SWEEP_KEYS, ""),
                ("Calibration problem files (`scenarios/tuning/*.toml`)", PROBLEM_KEYS, ""),
                ("A calibration problem's `[limits]`", LIMITS, "limits."),
                ("A sweep's or calibration problem's `[target]`", TARGET_KEYS, "target."),
                ("Mapping files of a CSV log (`--map`)", MAPPING_KEYS["column"], ""),
                ("Mapping files of an MDF4 log (`--map`)", MAPPING_KEYS["channel"], ""),
                ("Tolerance files (`--tolerance`): `[signal]` tables of", BAND_KEYS, "")]
    lines = []
    for title, keys, prefix in sections:
        lines += [f"## {title}", "", "| key | what |", "|---|---|"]
        lines += [f"| `{prefix}{key}` | {text.replace('|', chr(92) + '|')} |" for key, text in keys.items()]
        lines.append("")
    return lines


_CLASS = re.compile(r'^(?:partial\s+)?(package|model|connector|block|record|type)\s+(\w+)\s+"([^"]*)"', re.M)
_INFO = re.compile(r'Documentation\(info="((?:[^"\\]|\\.)*)"\)', re.S)


def modelica_classes(root: Path = MODELICA_DIR) -> list[tuple[str, str, str, str]]:
    """(qualified name, kind, description string, Documentation info text) of every class file."""
    classes = []
    for path in sorted(root.rglob("*.mo")):
        text = path.read_text()
        match = _CLASS.search(text)
        if match is None:
            continue
        parts = path.relative_to(root).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "package" else parts)
        info = _INFO.search(text)
        body = info.group(1).replace('\\"', '"') if info else ""
        classes.append((name, match.group(1), match.group(3), body))
    return classes


def _text(info: str) -> str:
    """The Documentation's HTML as Markdown-safe text (paragraphs kept)."""
    info = re.sub(r"</?html>", "", info)
    info = re.sub(r"<p>", "\n\n", info)
    info = re.sub(r"</?(code)>", "`", info)
    info = re.sub(r"</?(i)>", "*", info)
    info = re.sub(r"<[^>]+>", "", info)
    return html.unescape(re.sub(r"[ \t]*\n[ \t]*(?!\n)", " ", info)).strip()


def modelica_page() -> str:
    """Markdown: the library's classes with their description and documentation, by package."""
    lines = ["# The Modelica library", "",
             "Generated from the classes in `modelica/` (`dct_cosim.docsite`): each class's description",
             "string and its `Documentation(info=...)`, as a Modelica tool shows them.", ""]
    for name, kind, description, info in modelica_classes():
        depth = min(name.count(".") + 2, 4)
        lines += [f"{'#' * depth} `{name}` ({kind})", "", f"*{description}*", ""]
        if info:
            lines += [_text(info), ""]
    return "\n".join(lines)


def index_page(readme: Path) -> str:
    """The site's first page: the README, its links into docs/ made relative to the site (one
    text for both, so they cannot drift)."""
    return re.sub(r"\]\(docs/", "](", readme.read_text())


def write_text(path: Path, text: str) -> Path:
    """Write a generated page, leaving an unchanged one alone (it keeps its time for mkdocs serve)."""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def write_pages(folder: Path) -> list[Path]:
    """Write the generated reference pages into `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    pages = {"formats.md": formats_page(), "modelica.md": modelica_page()}
    return [write_text(folder / name, text) for name, text in pages.items()]


if __name__ == "__main__":
    for page in write_pages(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/reference")):
        print(page)
