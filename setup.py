"""The per-step Python compiled with mypyc where a C compiler is there (the controller package, the
contract's records, the master's step loop and the metrics' filters): the same source, the same
results, a few times faster. Without a compiler, or with DCT_COSIM_PURE_PYTHON=1, the package
installs as pure Python. The modules compiled and their sources' digests go to
`src/dct_cosim/compiled.json`: a source edited after the build makes the package run pure Python
(with a warning) until it is built again.

mypyc type-checks what it compiles with the project's modules and the standard library only: the
third-party packages are taken as untyped (`follow_imports = skip`), so that the build needs nothing but mypy (a fresh
build environment has no numpy, rumoca or fmpy) and compiles the same code whatever the
interpreter has installed.

A wheel (not the editable install, which reads them in place) carries the folders a run needs,
edited at the tree's root, as package data in `dct_cosim/data/` (dct_cosim.resources finds them).
"""

import hashlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
PACKAGE = ROOT / "src" / "dct_cosim"
COMPILED = sorted(str(p.relative_to(ROOT / "src")) for p in (PACKAGE / "control").glob("*.py")
                  if p.name != "__init__.py") + [f"dct_cosim/{name}.py"
                                                 for name in ("contract", "gearbox", "cosim/master_loop",
                                                              "analysis/filters")]
BUNDLED = ("modelica", "fmu/target", "fmu/runtime", "scenarios")  # as dct_cosim.resources.BUNDLED
LEFT_OUT = shutil.ignore_patterns("__pycache__", "*.pyc", "*_tuned*")  # what .gitignore keeps out of them

# the type check of the compiled modules: the project's modules and the standard library followed, the
# third-party packages they import skipped (untyped) whether installed or not
THIRD_PARTY = ("numpy", "scipy", "matplotlib", "rumoca", "fmpy", "asammdf", "pythonfmu", "dask", "distributed",
               "ziglang")
MYPYC_CONFIG = f"""\
[mypy]
ignore_missing_imports = True
check_untyped_defs = True

[mypy-{",".join(f"{name}.*" for name in THIRD_PARTY)}]
follow_imports = skip
follow_imports_for_stubs = True
"""


# the commands that build the package; setup.py read for anything else (an sdist, its metadata) leaves
# the tree's compiled modules and their record alone
BUILDS = {"build", "build_ext", "bdist_wheel", "editable_wheel", "develop", "install"}


def _extensions() -> list:
    if not BUILDS & set(sys.argv[1:]):
        return []
    stamp = PACKAGE / "compiled.json"
    stamp.unlink(missing_ok=True)
    if os.environ.get("DCT_COSIM_PURE_PYTHON") == "1":
        print("dct-cosim: DCT_COSIM_PURE_PYTHON=1: installed as pure Python")
        return []
    if shutil.which(os.environ.get("CC", "gcc")) is None:
        print("dct-cosim: no C compiler: installed as pure Python (apt-get install gcc to compile the controller)")
        return []
    try:
        from mypyc.build import mypycify
    except ImportError:
        print("dct-cosim: mypyc is not there: installed as pure Python")
        return []
    with tempfile.TemporaryDirectory() as work:
        config = Path(work) / "mypyc.ini"
        config.write_text(MYPYC_CONFIG)
        extensions = mypycify(["--config-file", str(config), *(f"src/{name}" for name in COMPILED)], opt_level="3")
    for extension in extensions:
        extension.optional = True  # a failed compilation leaves the pure Python in place
    digests = {name[:-3].replace("/", "."): hashlib.sha256((ROOT / "src" / name).read_bytes()).hexdigest()
               for name in COMPILED}
    stamp.write_text(json.dumps(digests, indent=1) + "\n")
    return extensions


class BuildWithData(build_py):
    """build_py that also copies the bundled folders into the package (not for an editable install)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        data = Path(self.build_lib) / "dct_cosim" / "data"
        shutil.rmtree(data, ignore_errors=True)
        for name in BUNDLED:
            shutil.copytree(ROOT / name, data / name, ignore=LEFT_OUT)


setup(ext_modules=_extensions(), cmdclass={"build_py": BuildWithData})
