"""The house as docs/layout.md draws it, read from the page and the code: the floors and their
rooms (the page's table, ground first), the package's modules and what each imports. The layout
test checks the imports against the floors; the site draws them (`diagrams.house_diagram`)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from dct_cosim.resources import DATA_ROOT, SOURCE_CHECKOUT

PACKAGE = Path(__file__).resolve().parents[1]


def layout_page() -> Path:
    """docs/layout.md, in the source tree (a wheel has no docs)."""
    if not SOURCE_CHECKOUT:
        raise FileNotFoundError("docs/layout.md: the house is read from a source tree, not an installed wheel")
    return DATA_ROOT / "docs" / "layout.md"


def modules() -> dict[str, Path]:
    """Every module of the package by its dotted name (a package as `name.__init__`)."""
    found = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        found[".".join(("dct_cosim", *parts))] = path
    return found


def floors(page: Path | None = None) -> list[tuple[str, list[str]]]:
    """(floor, the room names it lists) from the page's table, ground first."""
    rows = []
    for line in (page or layout_page()).read_text().splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0] not in ("floor", "---"):
            rows.append((cells[0], re.findall(r"`([\w/]+\.py|[\w]+/)`", cells[1])))
    return rows


def room_modules(room: str, known: dict[str, Path]) -> list[str]:
    """The modules a room of the page names: a file (`files.py`, `control/tcu.py`) or a whole
    sub-package (`reference/`)."""
    if room.endswith("/"):
        package = "dct_cosim." + room.rstrip("/")
        return [name for name in known if name == f"{package}.__init__" or name.startswith(package + ".")]
    return ["dct_cosim." + room.removesuffix(".py").replace("/", ".")]


def floor_of(known: dict[str, Path], rows: list[tuple[str, list[str]]]) -> dict[str, int]:
    """Each placed module's floor (0 is the ground); a name the page lists that is no module
    raises, naming it."""
    placed: dict[str, int] = {}
    for level, (floor, rooms) in enumerate(rows):
        for room in rooms:
            names = room_modules(room, known)
            if not names or not all(name in known for name in names):
                raise LookupError(f"layout.md names {room} ({floor}): no such module")
            for name in names:
                placed.setdefault(name, level)  # a package's file listed again inside it stays where it is
    return placed


def imported(path: Path, known: dict[str, Path]) -> set[str]:
    """The package's modules `path` imports anywhere in it (a `from dct_cosim.x import y` of a
    module y counts as importing y)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("dct_cosim"):
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names
                         if f"{node.module}.{alias.name}" in known)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.startswith("dct_cosim."))
    return {name if name in known else f"{name}.__init__" for name in found if name != "dct_cosim"}
