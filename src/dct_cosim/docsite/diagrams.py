"""Diagrams drawn from the code, as Mermaid text that the site renders: the TCU's states and
phases (from `tcu.TRANSITIONS` and `shift_record.SEQUENCES`), a driveline's structure (from its Modelica
components and connect equations) and the house's floors (from docs/layout.md and every module's
imports). A change of the controller, the model or the imports changes its picture."""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass
from pathlib import Path

from dct_cosim.docsite import house
from dct_cosim.resources import MODELICA_DIR


def _label(name: str) -> str:
    return name.replace("_", " ")


# a sentence ends at a full stop and a space, but not after an abbreviation such as "Fig." or "Eq."
_SENTENCE_END = re.compile(r"(?<!\bFig)(?<!\bEq)(?<!\bEqs)(?<!\be\.g)(?<!\bi\.e)\.\s")


def _first_sentence(cls: type) -> str:
    """The first sentence of a class's text, fit for a Markdown table cell."""
    text = " ".join((inspect.getdoc(cls) or "").split())
    sentence = _SENTENCE_END.split(text, maxsplit=1)[0].rstrip(".")
    return sentence.replace("|", "\\|") + "."


# -- the controller ---------------------------------------------------------------------------------

def controller_diagram() -> str:
    """The TCU's drive-off phases with the transitions it allows, and the shift as a composite
    state holding each shift type's sequence of phases."""
    from dct_cosim.control.shift_record import SEQUENCES
    from dct_cosim.control.tcu import AFTER_SHIFT, TRANSITIONS

    lines = ["stateDiagram-v2", "    direction LR"]
    for phase, following in TRANSITIONS.items():
        lines += [f"    {phase} --> {target}" for target in sorted(following)]
    lines.append(f"    shift --> {AFTER_SHIFT}: completed or aborted")
    lines.append("    shift --> shift: change of mind")
    lines.append("    state shift {")
    for kind, phases in SEQUENCES.items():
        ids = [f"{kind}_{phase}" for phase in phases]
        lines.append(f'        state "{_label(kind)}" as {kind} {{')
        lines += [f'            state "{_label(phase)}" as {node}' for phase, node in zip(phases, ids, strict=True)]
        lines.append(f"            [*] --> {ids[0]}")
        lines += [f"            {a} --> {b}" for a, b in zip(ids, ids[1:], strict=False)]
        lines.append(f"            {ids[-1]} --> [*]")
        lines.append("        }")
    lines.append("    }")
    return "\n".join(lines)


def controller_phases_table() -> str:
    """Markdown: each phase the diagram shows, with the first sentence of its class's text."""
    from dct_cosim.control.drive_off import DRIVE_OFF_PHASES
    from dct_cosim.control.shifts import SHIFT_PHASES

    rows = ["| phase | what it does |", "| --- | --- |"]
    for name, cls in (*DRIVE_OFF_PHASES.items(), *SHIFT_PHASES.items()):
        rows.append(f"| {_label(name)} | {_first_sentence(cls)} |")
    return "\n".join(rows)


# -- a driveline --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Component:
    """A component declaration of a Modelica model: its instance name, class and description."""

    name: str
    cls: str
    description: str


@dataclass(frozen=True)
class Connection:
    """A connect equation between two components' connectors."""

    a: str
    a_port: str
    b: str
    b_port: str


_EXTENDS = re.compile(r"^\s*extends\s+([\w.]+)", re.M)
_DECLARATION = re.compile(r'^\s*((?:Components|Sources|Sensors|Thermal|Vehicle|Tables)\.\w+)\s+(\w+)\b[^";]*'
                          r'(?:\([^;]*\))?\s*"([^"]*)"\s*;', re.M)
_CONNECT = re.compile(r"connect\(\s*(\w+)\.(\w+)\s*,\s*(\w+)\.(\w+)\s*\)")


def _model_file(model: str, root: Path) -> Path:
    path = root.joinpath(*model.split(".")).with_suffix(".mo")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no Modelica file for {model}")
    return path


def model_structure(model: str, root: Path = MODELICA_DIR) -> tuple[list[Component], list[Connection]]:
    """The components and connections of a model of the library, its base classes' included."""
    text = _model_file(model, root).read_text()
    components: list[Component] = []
    connections: list[Connection] = []
    package = model.rsplit(".", 1)[0]
    for base in _EXTENDS.findall(text):
        inherited = model_structure(base if "." in base else f"{package}.{base}", root)
        components += inherited[0]
        connections += inherited[1]
    components += [Component(name, cls, description) for cls, name, description in _DECLARATION.findall(text)]
    connections += [Connection(*match) for match in _CONNECT.findall(text)]
    return components, connections


# node shapes by component class, so that a clutch looks like a clutch wherever it is
_SHAPES = {"Clutch": "{{%s}}", "Synchronizer": "{{%s}}", "IdealGear": "[/%s\\]", "SpringDamper": "([%s])",
           "Engine": "[[%s]]", "Vehicle": "[[%s]]", "Brake": "{{%s}}", "Fixed": "[%s]"}


def driveline_diagram(model: str, root: Path = MODELICA_DIR) -> str:
    """A flowchart of a driveline: a node per component (its name and class), a solid line per
    mechanical connection (flanges), a dotted one per heat path (ports)."""
    components, connections = model_structure(model, root)
    names = {component.name for component in components}
    lines = ["flowchart LR"]
    for component in components:
        short = component.cls.rsplit(".", 1)[-1]
        shape = _SHAPES.get(short, "[%s]").replace("%s", f'"{component.name}<br/><small>{short}</small>"')
        lines.append(f"    {component.name}{shape}")
    for c in connections:
        if c.a not in names or c.b not in names:
            raise ValueError(f"{model}: connect({c.a}.{c.a_port}, {c.b}.{c.b_port}) names no component of it")
        heat = "flange" not in c.a_port
        lines.append(f"    {c.a} {'-.-' if heat else '---'} {c.b}")
    return "\n".join(lines)


def components_table(model: str, root: Path = MODELICA_DIR) -> str:
    """Markdown: the driveline's components with their class and description string."""
    rows = ["| component | class | what it is |", "| --- | --- | --- |"]
    rows += [f"| `{c.name}` | `{c.cls}` | {c.description} |" for c in model_structure(model, root)[0]]
    return "\n".join(rows)


# -- the house ----------------------------------------------------------------------------------------

def house_diagram(page: Path | None = None) -> str:
    """The floors of docs/layout.md, ground at the bottom, each with its rooms, and an arrow from
    a floor to each floor below it that its modules import, with the number of imports."""
    known, rows = house.modules(), house.floors(page)
    floor = house.floor_of(known, rows)
    counts: dict[tuple[int, int], int] = {}
    for name, path in known.items():
        for target in house.imported(path, known):
            if name in floor and target in floor and floor[target] != floor[name]:
                key = (floor[name], floor[target])
                counts[key] = counts.get(key, 0) + 1
    lines = ["flowchart TB"]
    for level, (title, rooms) in enumerate(rows):
        shown = list(dict.fromkeys(room if room.endswith("/") else Path(room).stem for room in rooms))
        wrapped = "<br/>".join(", ".join(shown[i:i + 5]) for i in range(0, len(shown), 5))
        lines.append(f'    floor{level}["<b>{title}</b><br/><small>{wrapped}</small>"]')
    for (above, below), count in sorted(counts.items(), reverse=True):
        lines.append(f"    floor{above} -->|{count}| floor{below}")
    return "\n".join(lines)
