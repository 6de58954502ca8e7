"""The controller compiled (mypyc) and as Python source give the same runs to the bit; an edited
source is run from its Python until it is compiled again."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import pytest
from conftest import missing

from dct_cosim import compilation
from dct_cosim.control import tcu
from dct_cosim.resources import SCENARIO_DIR

SCENARIOS = ["upshift_1_2_short", "battery/kickdown_6_3", "battery/tip_in_tip_out", "battery/hill_start_20pct",
             "battery/change_of_mind_3_4_3", "battery/coast_down_to_stop", "battery/reverse_launch"]
FINGERPRINT = """
import hashlib, json, sys
from dct_cosim import compilation
from dct_cosim.cosim.master import run
from dct_cosim.resources import SCENARIO_DIR
from dct_cosim.inputs.scenario import load_scenario
digests = {}
for name in sys.argv[1:]:
    result = run(load_scenario(SCENARIO_DIR / f"{name}.toml"), progress=False)
    digests[name] = hashlib.sha256(result.outputs.tobytes() + result.inputs.tobytes()
                                   + json.dumps(result.shifts, default=str).encode()).hexdigest()
print(json.dumps({"mode": compilation.MODE, "digests": digests}))
"""


def _fingerprints(pure: bool) -> dict:
    environment = {**os.environ, "DCT_COSIM_PURE_PYTHON": "1" if pure else "0"}
    done = subprocess.run([sys.executable, "-c", FINGERPRINT, *SCENARIOS], capture_output=True, text=True,
                          env=environment, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_compiled_and_the_python_controller_run_the_battery_alike(fmu):
    fmu()
    if not compilation.compiled_modules():
        missing("the controller is not compiled", "a C compiler (gcc) and pip install -e . compile it")
    compiled, pure = _fingerprints(pure=False), _fingerprints(pure=True)
    assert compiled["mode"] == "compiled" and pure["mode"].startswith("pure Python")
    assert compiled["digests"] == pure["digests"]


def test_an_edited_source_is_stale_and_the_rest_is_not(tmp_path):
    source = compilation._source("dct_cosim.control.tcu")
    digest = hashlib.sha256(source.read_bytes()).hexdigest()
    assert compilation.stale_sources({"dct_cosim.control.tcu": digest}) == []
    assert compilation.stale_sources({"dct_cosim.control.tcu": "0" * 64}) == ["dct_cosim.control.tcu"]


def test_this_process_runs_the_way_it_says(fmu):
    assert compilation.is_compiled(tcu) == (compilation.MODE == "compiled")
    assert (SCENARIO_DIR / "upshift_1_2_short.toml").is_file()
    if os.environ.get("CI") and compilation.MODE != "compiled":
        pytest.fail(f"CI installs the compiled controller; this one runs {compilation.MODE}")


def test_a_scenario_copies_and_pickles_whole_compiled_or_not(fmu):
    # (the native classes mypyc makes are made again only through their __init__)
    import copy
    import pickle

    import numpy as np

    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario

    fmu()
    scenario = load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml")
    original = run(scenario, progress=False)
    for again in (copy.deepcopy(scenario), pickle.loads(pickle.dumps(scenario))):
        assert again.calibration is not scenario.calibration
        assert np.array_equal(run(again, progress=False).outputs, original.outputs)


def test_an_extension_without_its_record_is_not_run(tmp_path):
    # a compiled module's extension beside its source with no compiled.json (a stamp lost): nothing
    # says it is that source's, so the source runs, and says so; here the extension is not even one
    import importlib.machinery
    import shutil
    import subprocess
    import sys

    package = tmp_path / "src" / "dct_cosim"  # a source tree of its own, its data folders the real ones
    for name in ("modelica", "fmu", "scenarios"):
        (tmp_path / name).symlink_to(compilation.PACKAGE.parents[1] / name)
    shutil.copytree(compilation.PACKAGE, package, ignore=shutil.ignore_patterns("*.so", "*.pyd", "compiled.json",
                                                                                "__pycache__"))
    (package / "control" / f"tables{importlib.machinery.EXTENSION_SUFFIXES[0]}").write_bytes(b"not a library")
    probe = ("import warnings; warnings.simplefilter('always')\n"
             "from dct_cosim import compilation\nimport dct_cosim.control.tables as tables\n"
             "print(compilation.MODE); print(tables.__file__)")
    done = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(tmp_path / "src")}, timeout=120)
    assert done.returncode == 0, done.stderr
    mode, where = done.stdout.split("\n")[:2]
    assert mode == "pure Python (compiled extensions without their record)" and where.endswith("tables.py")
    assert "dct_cosim.control.tables" in done.stderr and "has a compiled extension but no record" in done.stderr


def _written_out_records() -> list[type]:
    """The dataclasses of the compiled modules whose `__init__` is written out (init=False)."""
    import dataclasses
    import importlib

    from dct_cosim.compilation import PACKAGE

    records = []
    for source in sorted([*(PACKAGE / "control").glob("*.py"), PACKAGE / "contract.py"]):
        module = importlib.import_module(f"dct_cosim.{source.relative_to(PACKAGE).with_suffix('').as_posix()}"
                                         .replace("/", "."))
        records += [value for value in vars(module).values()
                    if isinstance(value, type) and value.__module__ == module.__name__
                    and dataclasses.is_dataclass(value) and not value.__dataclass_params__.init]  # type: ignore[attr-defined]
    return records


def _declared_types(record: type) -> dict[str, str]:
    """The record's field annotations as its source writes them (a compiled class keeps no usable ones)."""
    import ast
    import importlib

    source = importlib.import_module(record.__module__).__file__
    assert source is not None
    python = source[: source.index(".", source.rindex("/"))] + ".py"
    tree = ast.parse(open(python).read())
    body = next(node for node in tree.body if isinstance(node, ast.ClassDef) and node.name == record.__name__).body
    return {node.target.id: ast.unparse(node.annotation) for node in body
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)}


def _sample(kind: str, i: int):
    """A value of the declared type `kind`, told apart from every other field's."""
    if kind.startswith("tuple"):
        return (i, f"reason {i}")
    if kind.startswith("bool"):
        return i % 2 == 0
    if kind.startswith("int"):
        return i + 1
    if kind.startswith("str"):
        return f"text {i}"
    return i + 0.25


def test_the_records_written_out_for_the_compiler_are_the_per_step_ones():
    # (mypyc runs a dataclass's generated __init__ interpreted: 25 000 instructions for the 44
    # measurements of a step, against about 1 500 written out)
    names = {record.__name__ for record in _written_out_records()}
    assert {"Measurements", "PlantInputs", "Commands", "DriverOutputs", "DriverInputs", "DriveOffCommands",
            "ShiftCommands"} <= names


@pytest.mark.parametrize("record", _written_out_records(), ids=lambda record: record.__name__)
def test_a_written_out_init_takes_the_declared_fields_in_order_with_their_defaults(record):
    import dataclasses

    declared, types = dataclasses.fields(record), _declared_types(record)
    values = [_sample(types[field.name], i) for i, field in enumerate(declared)]
    for made in (record(*values), record(**{field.name: value for field, value in zip(declared, values, strict=True)})):
        assert [getattr(made, field.name) for field in declared] == values
        assert dataclasses.astuple(made) == tuple(values)
    required = [field for field in declared if field.default is dataclasses.MISSING]
    defaulted = record(*values[:len(required)])
    assert [getattr(defaulted, field.name) for field in declared[len(required):]] == \
        [field.default for field in declared[len(required):]]
    with pytest.raises(TypeError):
        record(*values, values[0])  # one more than declared
