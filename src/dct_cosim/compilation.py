"""Which of the package's modules run compiled (mypyc) and which as Python source.

`pip install -e .` compiles the controller package and the contract's records where a C compiler
is there (setup.py) and records the sources it compiled (`compiled.json`, their SHA-256). At
import, the compiled modules are used unless DCT_COSIM_PURE_PYTHON=1 is set, or a compiled
module's source has changed since it was built (an edit in an editable install): then every one
of them is imported from its source, with a warning for the edit, so that a change always takes
effect and the two never mix. Both give the same results to the bit.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import sys
import warnings
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
STAMP = PACKAGE / "compiled.json"


def compiled_modules() -> dict[str, str]:
    """The modules built compiled, with their sources' digests at the build (none: pure Python)."""
    try:
        return json.loads(STAMP.read_text())
    except (OSError, ValueError):
        return {}


def _source(module: str) -> Path:
    return PACKAGE.joinpath(*module.split(".")[1:]).with_suffix(".py")


def stale_sources(modules: dict[str, str]) -> list[str]:
    """The compiled modules whose source is not the one they were built from."""
    return [name for name, digest in modules.items()
            if not _source(name).is_file() or hashlib.sha256(_source(name).read_bytes()).hexdigest() != digest]


class _SourceFirst(importlib.abc.MetaPathFinder):
    """Imports the compiled modules from their Python source."""

    def __init__(self, modules: set[str]) -> None:
        self.modules = modules

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in self.modules:
            return None
        return importlib.util.spec_from_file_location(fullname, _source(fullname))


def unrecorded_extensions() -> list[str]:
    """The package's modules that have a compiled extension beside their source but no record of
    what it was built from (a stamp lost, or removed by a later pure build): nothing says whether
    the extension is that source's."""
    found = []
    for extension in sorted([*PACKAGE.rglob("*.so"), *PACKAGE.rglob("*.pyd")]):
        source = extension.with_name(extension.name.split(".")[0] + ".py")
        if source.is_file():
            parts = source.relative_to(PACKAGE).with_suffix("").parts
            found.append(".".join((PACKAGE.name, *parts)))
    return found


def is_compiled(module: object) -> bool:
    """Does `module` run compiled?"""
    return not str(getattr(module, "__file__", "")).endswith(".py")


def choose() -> str:
    """Install the source-first importer where the modules are to run as Python; how they run."""
    modules = compiled_modules()
    if not modules:
        unrecorded = unrecorded_extensions()
        if not unrecorded:
            return "pure Python (not compiled)"
        # extensions nobody vouches for may be of an older source: the source is what runs
        modules = dict.fromkeys(unrecorded, "")
        why = "pure Python (compiled extensions without their record)"
        warnings.warn(f"dct-cosim: {unrecorded[0]} (and {len(unrecorded) - 1} more) has a compiled extension but no "
                      f"record of its source ({STAMP.name}): running the Python source; `pip install -e .` "
                      "compiles it again", stacklevel=2)
    elif os.environ.get("DCT_COSIM_PURE_PYTHON") == "1":
        why = "pure Python (DCT_COSIM_PURE_PYTHON=1)"
    else:
        stale = stale_sources(modules)
        if not stale:
            return "compiled"
        why = f"pure Python ({stale[0]} changed since it was compiled)"
        warnings.warn(f"dct-cosim: {stale[0]} (and {len(stale) - 1} more) changed since it was compiled: running "
                      f"the Python source; `pip install -e .` compiles it again", stacklevel=2)
    if not any(isinstance(finder, _SourceFirst) for finder in sys.meta_path):
        sys.meta_path.insert(0, _SourceFirst(set(modules)))
    return why


MODE = choose()
