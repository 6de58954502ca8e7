"""The project's input files: TOML read (one error naming the file for a missing, unreadable or
malformed one), validated key by key (`Table`: every problem one ScenarioError naming the file,
the key, what was expected and what was found), varied by dotted path (sweeps, calibration)
and written back; and any result file written whole or not at all (`write_atomic`).

The bottom of the house: it imports nothing of dct-cosim's.
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
import tempfile
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


class ScenarioError(ValueError):
    """A scenario, vehicle or calibration file is malformed."""


def describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return f"{type(value).__name__} {value!r}"


def finite_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class KeyRead:
    """One key a loader asked a file for: the schema as the loaders check it (see `Table.readings`)."""

    path: Path             # the file
    key: str               # dotted path in the file, list items as [k]
    kind: str              # number, integer, string, boolean, table, tables, strings, numbers, pairs, file
    default: Any           # ... (Ellipsis): required
    expected: str          # what the loader says it expects (range, unit)


class Table:
    """A TOML table being read: remembers the file and the dotted path for messages. While
    `Table.readings` is a list, every key asked for is appended to it (the documentation of the
    file formats is made from what the loaders ask, so it cannot drift from them)."""

    readings: list[KeyRead] | None = None

    def __init__(self, data: dict, path: Path, prefix: str = "") -> None:
        self.data, self.path, self.prefix = data, path, prefix
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def error(self, name: str, expected: str, found: Any = None, missing: bool = False) -> ScenarioError:
        if missing:
            return ScenarioError(f"{self.path}: key '{self.key(name)}': expected {expected}, found nothing (missing)")
        return ScenarioError(f"{self.path}: key '{self.key(name)}': expected {expected}, found {describe(found)}")

    def get(self, name: str, kind: str, default: Any = ..., check: Callable[[Any], bool] | None = None,
            expected: str | None = None) -> Any:
        self.used.add(name)
        expectation = expected or (str(check) if isinstance(check, Check) else kind)
        if Table.readings is not None:
            Table.readings.append(KeyRead(self.path, self.key(name), kind, default, expectation))
        if name not in self.data:
            if default is ...:
                raise self.error(name, expectation, missing=True)
            return default
        value = self.data[name]
        if kind == "number":
            if not finite_number(value):
                raise self.error(name, expectation, value)
            value = float(value)
        elif kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.error(name, expectation, value)
        elif kind == "string":
            if not isinstance(value, str):
                raise self.error(name, expectation, value)
        elif kind == "boolean":
            if not isinstance(value, bool):
                raise self.error(name, expectation, value)
        elif kind == "table":
            if not isinstance(value, dict):
                raise self.error(name, expectation, value)
            return Table(value, self.path, f"{self.key(name)}.")
        elif kind == "tables":
            if not isinstance(value, list) or not all(isinstance(item, dict) for item in value):
                raise self.error(name, expectation, value)
            return [Table(item, self.path, f"{self.key(name)}[{index}].") for index, item in enumerate(value)]
        elif kind == "strings":
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise self.error(name, expectation, value)
            value = list(value)
        elif kind == "numbers":
            if not isinstance(value, list) or not value or not all(finite_number(v) for v in value):
                raise self.error(name, expectation, value)
            value = [float(v) for v in value]
        elif kind == "pairs":
            if not isinstance(value, list) or not value or not all(
                    isinstance(p, list) and len(p) == 2 and all(
                        isinstance(v, (int, float)) and not isinstance(v, bool) for v in p) for p in value):
                raise self.error(name, expectation, value)
            value = [(float(a), float(b)) for a, b in value]
            if any(b[0] <= a[0] for a, b in zip(value, value[1:], strict=False)):
                raise self.error(name, f"{expectation} with strictly increasing times", value)
        else:  # pragma: no cover - programming error
            raise AssertionError(kind)
        if check is not None and not check(value):
            raise self.error(name, expectation, value)
        return value

    def file(self, name: str) -> Path:
        relative = self.get(name, "string", expected="a path to a TOML file")
        target = (self.path.parent / relative).resolve()
        if not target.is_file():
            why = "is a folder" if target.is_dir() else "does not exist"
            raise ScenarioError(f"{self.path}: key '{self.key(name)}': expected an existing file, "
                                f"found '{relative}' ({target} {why})")
        return target

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ScenarioError(f"{self.path}: unknown key '{self.key(unknown[0])}' "
                                f"(expected one of: {', '.join(sorted(self.used))})")


def read_toml_file(path: Path, error: type[ValueError] = ScenarioError) -> dict:
    """A TOML document, or one error naming the file: missing, a folder, not UTF-8 text (a
    byte-order mark is accepted, as editors on Windows write one), not TOML."""
    if path.is_dir():
        raise error(f"{path}: is a folder, expected a TOML file")
    if not path.is_file():
        raise error(f"{path}: file not found")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as bad:
        line = raw[:bad.start].count(b"\n") + 1
        raise error(f"{path}: line {line}: not UTF-8 text (byte 0x{raw[bad.start]:02x}); save the file as UTF-8") \
            from bad
    try:
        return _copy_tree(_parse_toml(text))
    except tomllib.TOMLDecodeError as bad:
        raise error(f"{path}: not valid TOML: {bad}") from bad


def _copy_tree(value: Any) -> Any:
    """A parsed TOML document's copy: its tables and arrays made again, its values (strings,
    numbers, booleans, dates: all immutable) shared; copy.deepcopy's memo made it 60 % of a sweep
    point's scenario load."""
    if isinstance(value, dict):
        return {key: _copy_tree(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_copy_tree(item) for item in value]
    return value


@functools.lru_cache(maxsize=64)
def _parse_toml(text: str) -> dict:
    """Parsed TOML by the file's text: a sweep loads the same vehicle and calibration files for
    every point, and parsing them was a quarter of a point's overhead (the caller gets a copy)."""
    return tomllib.loads(text)


def dump_toml(data: dict, prefix: str = "") -> str:
    """A small TOML writer for calibration data: tables, numbers, strings and nested lists."""
    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {type(v).__name__} to TOML")

    lines = [f"{json.dumps(k) if not k.replace('_', '').isalnum() else k} = {value(v)}"
             for k, v in data.items() if not isinstance(v, dict)]
    text = "\n".join(lines) + ("\n" if lines else "")
    for key, sub in data.items():
        if isinstance(sub, dict):
            name = f"{prefix}{key}"
            text += f"\n[{name}]\n" + dump_toml(sub, f"{name}.")
    return text


def read_with_overrides(path: Path, overrides: dict[str, Any] | None = None) -> dict:
    data = read_toml_file(path)
    for key, value in (overrides or {}).items():
        set_path(data, key, value, path)
    return data


_PATH_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def split_path(key: str) -> list[str | int]:
    """A dotted path into its parts: `power_on_upshift.off_going_torque_ratio[2][0]` gives
    `['power_on_upshift', 'off_going_torque_ratio', 2, 0]`."""
    parts: list[str | int] = []
    for name, index in _PATH_PART.findall(key):
        parts.append(int(index) if index else name)
    return parts


def set_path(data: dict, key: str, value: Any, path: Path) -> None:
    """Replace an existing value in a TOML document by its dotted path (for sweeps)."""
    parts = split_path(key)
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        exists = (isinstance(node, dict) and isinstance(part, str) and part in node) or (
            isinstance(node, list) and isinstance(part, int) and part < len(node))
        if not exists:
            raise ScenarioError(f"{path}: no value at '{key}' to vary (stopped at {part!r})")
        if last:
            old = node[part]
            if isinstance(old, (dict, list)) or isinstance(old, bool) != isinstance(value, bool):
                raise ScenarioError(f"{path}: '{key}' holds {describe(old)}, cannot set it to {value!r}")
            node[part] = value
        else:
            node = node[part]


class Check:
    """A check of a value that says what it lets through (for messages and the documentation)."""

    def __init__(self, test: Callable[[float], bool], text: str) -> None:
        self.test, self.text = test, text

    def __call__(self, value: float) -> bool:
        return self.test(value)

    def __str__(self) -> str:
        return self.text


def in_range(low: float, high: float) -> Check:
    return Check(lambda v: low <= v <= high, f"a number in {low:g}..{high:g}")


positive = Check(lambda v: v > 0, "a number > 0")


def write_atomic(path: Path, data: bytes) -> None:
    """Write bytes to `path` through a temporary file in the same folder and a rename. A symlink
    (a dangling one too) is written through: its target gets the bytes, the link stays."""
    path = Path(os.path.realpath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.chmod(temporary, 0o644)  # mkstemp creates 0600; results are for everyone to read
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def finite_json(value):
    """Metrics for JSON: a number that is not finite (not computed, or a run that never started)
    becomes null."""
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    if isinstance(value, (float, np.floating)) and not math.isfinite(value):
        return None
    return value
