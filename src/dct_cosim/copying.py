"""Copies and pickles of compiled classes: mypyc's native classes are made again only through
their `__init__`, so each record the package hands out says how (`__reduce__`): with its fields'
values, as a dataclass's own copy would be made. Pure Python copies them the same way."""

from __future__ import annotations

from dataclasses import fields
from typing import Any


def by_fields(record: Any) -> tuple[Any, ...]:
    """`__reduce__` of a dataclass: its type and its fields' values, in order."""
    return (type(record), tuple(getattr(record, field.name) for field in fields(record)))
