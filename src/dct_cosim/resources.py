"""Where the files a run needs are: the data the package carries and the folder it builds in.

The Modelica library (`modelica/`), the FMU's target and runtime (`fmu/target/`, `fmu/runtime/`) and
the scenarios with their cycles, vehicles and calibrations (`scenarios/`) are edited at the root of
the source tree. A wheel carries them as package data (`dct_cosim/data/`, copied there by setup.py),
found through `importlib.resources`; a source checkout (the editable install) has no such folder
and reads them where they are edited. One is chosen at import, the same for every module.

What the package builds (the FMU, the C stepper, exported FMUs) goes to the build folder:
`$DCT_COSIM_CACHE` where it is set; `fmu/build/` in a source checkout; in an installed package,
whose folder may be read-only, the user's cache folder in the platform's convention
(`$XDG_CACHE_HOME/dct-cosim` or `~/.cache/dct-cosim` on Linux, `~/Library/Caches/dct-cosim` on
macOS, `%LOCALAPPDATA%\\dct-cosim\\Cache` on Windows).
"""

from __future__ import annotations

import importlib.resources
import os
import shutil
import sys
import tempfile
from pathlib import Path

# the folders of the source tree that a wheel carries, by their path from the tree's root
BUNDLED = ("modelica", "fmu/target", "fmu/runtime", "scenarios")
CACHE_VARIABLE = "DCT_COSIM_CACHE"

_PACKAGE = Path(str(importlib.resources.files("dct_cosim")))
_SOURCE_ROOT = _PACKAGE.parents[1]  # the tree's root, where the package is src/dct_cosim


class DataError(RuntimeError):
    """The package's data are not where it expects them; the message says what to do."""


def _data_root() -> tuple[Path, bool]:
    """The folder that holds the bundled folders, and whether it is a source checkout."""
    installed = _PACKAGE / "data"
    if installed.is_dir():
        return installed, False
    if (_SOURCE_ROOT / "modelica").is_dir() and (_SOURCE_ROOT / "src" / "dct_cosim").is_dir():
        return _SOURCE_ROOT, True
    raise DataError(f"dct-cosim: no data folder in {_PACKAGE} (expected {installed} in an installed wheel, or "
                    f"{_SOURCE_ROOT / 'modelica'} in a source checkout): reinstall the package "
                    "(pip install --force-reinstall dct-cosim)")


DATA_ROOT, SOURCE_CHECKOUT = _data_root()
MODELICA_DIR = DATA_ROOT / "modelica"
TARGET_DIR = DATA_ROOT / "fmu" / "target"
RUNTIME_DIR = DATA_ROOT / "fmu" / "runtime"
SCENARIO_DIR = DATA_ROOT / "scenarios"


def user_cache_dir() -> Path:
    """The user's cache folder for dct-cosim, in the platform's convention."""
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "dct-cosim" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "dct-cosim"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dct-cosim"


def build_root() -> Path:
    """The folder the package builds into (see the module's text)."""
    chosen = os.environ.get(CACHE_VARIABLE)
    if chosen:
        return Path(chosen).expanduser().resolve()
    if SOURCE_CHECKOUT:
        return DATA_ROOT / "fmu" / "build"
    return user_cache_dir()


BUILD_DIR = build_root()


# the folders of scenarios/ that hold scenario files; the others hold what scenarios name (vehicles,
# calibrations, cycles) or files of other kinds (sweeps, calibration problems)
SCENARIO_FOLDERS = ("", "battery", "drives", "cars")


def bundled_scenarios() -> list[Path]:
    """Every scenario file the package ships (its vehicles and calibrations come with them)."""
    return sorted(path for name in SCENARIO_FOLDERS for path in (SCENARIO_DIR / name).glob("*.toml"))


def copy_scenarios(folder: Path) -> Path:
    """Copy the bundled scenarios folder (scenarios, vehicles, calibrations, cycles, sweeps and
    calibration problems: the files name each other by relative paths, which hold in the copy) into
    `folder`, missing or empty (a symlink is followed); returns it. Nothing is replaced: a file, or
    a folder that holds anything, is refused. The copy is whole or not there: made beside the
    folder and renamed into place."""
    target = folder.resolve()
    if target.exists() and not target.is_dir():
        raise OSError(f"{folder}: exists and is not a folder")
    if target.is_dir() and any(target.iterdir()):
        raise OSError(f"{folder}: is not empty (nothing in it is replaced): give a new or empty folder")
    target.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        shutil.copytree(SCENARIO_DIR, work / "copy", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        if target.is_dir():
            target.rmdir()  # empty: checked above; a file put there meanwhile makes this fail
        os.replace(work / "copy", target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target
