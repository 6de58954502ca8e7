"""The documentation: the site builds with --strict (a broken link or a missing reference fails),
the file-format reference holds every key of every bundled file, every Modelica class is
documented."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

from dct_cosim.docsite.reference import formats_page, key_readings, modelica_classes, reference_key
from dct_cosim.resources import MODELICA_DIR, SCENARIO_DIR, bundled_scenarios

REPOSITORY = Path(__file__).resolve().parents[1]  # where mkdocs.yml is


def _keys(table: dict, prefix: str = "") -> list[str]:
    keys = []
    for key, value in table.items():
        keys.append(prefix + key)
        if isinstance(value, dict):
            keys += _keys(value, f"{prefix}{key}.")
        elif isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
            for item in value:
                keys += _keys(item, f"{prefix}{key}[].")
    return keys


def test_the_site_builds_strictly(tmp_path):
    # not -q: it drops the warnings that --strict counts, and the build would pass with them
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=REPOSITORY, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert not re.search(r"^WARNING\s+-", done.stderr, re.M), done.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "formats" / "index.html").is_file()
    assert "dct_cosim.master.run" in (tmp_path / "site" / "api" / "index.html").read_text()
    # the first page is the README's text, its links into the site
    first = (tmp_path / "site" / "index.html").read_text()
    assert "Two commands on a fresh machine" in first and 'href="ci/"' in first and 'href="docs/' not in first


def test_every_key_of_every_bundled_file_is_in_the_file_format_reference():
    documented = {role: {reading.key for reading in readings} for role, readings in key_readings().items()}
    files = {"scenario": bundled_scenarios(), "vehicle": sorted((SCENARIO_DIR / "vehicles").glob("*.toml")),
             "calibration": sorted((SCENARIO_DIR / "calibration").glob("*.toml")),
             "suite": sorted((SCENARIO_DIR / "suites").glob("*.toml"))}
    for role, paths in files.items():
        for path in paths:
            for key in _keys(tomllib.loads(path.read_text())):
                key = reference_key(key)
                assert key in documented[role], f"{path.name}: key {key!r} is not in the {role} file reference"
    # and each says what it expects, not only its type
    for readings in key_readings().values():
        for reading in readings:
            assert reading.expected not in ("number", "integer", "string", "boolean", "table", "numbers", "pairs"), \
                reading.key
    page = formats_page()
    assert "| `launch.pid.kp` | number | required |" in page


def test_every_modelica_class_has_its_documentation():
    classes = modelica_classes()
    files = sorted(MODELICA_DIR.rglob("*.mo"))
    assert len(classes) == len(files) and len(classes) > 40
    for name, _kind, description, info in classes:
        assert description and len(re.sub(r"<[^>]+>", "", info)) > 40, f"{name}: no Documentation(info=...)"


def test_every_key_of_the_bundled_sweep_and_problem_files_is_declared_and_documented():
    from dct_cosim.calibrate import PROBLEM_KEYS
    from dct_cosim.sweep import SWEEP_KEYS

    page = formats_page()
    for folder, declared in (("sweeps", SWEEP_KEYS), ("tuning", PROBLEM_KEYS)):
        for path in sorted((SCENARIO_DIR / folder).glob("*.toml")):
            for key in tomllib.loads(path.read_text()):
                assert key in declared, f"{path.name}: key {key!r} is not declared"
    for key in (*SWEEP_KEYS, *PROBLEM_KEYS):
        assert f"| `{key}` |" in page
