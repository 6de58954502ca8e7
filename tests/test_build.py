"""The build command: rebuild only on change, clear messages for Modelica errors and missing tools."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from dct_cosim.cli import main
from dct_cosim.plants.build import BuildError, build_fmu
from dct_cosim.resources import MODELICA_DIR

pytestmark = pytest.mark.fmu  # every test here builds (or sets out to build) an FMU from the Modelica source


def test_second_build_is_skipped(tmp_path):
    first = build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path)
    mtime = first.stat().st_mtime_ns
    second = build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path)
    assert second == first and second.stat().st_mtime_ns == mtime


def test_a_changed_source_rebuilds(tmp_path):
    library = tmp_path / "modelica"
    shutil.copytree(MODELICA_DIR, library)
    out = tmp_path / "build"
    first = build_fmu("DCT.Examples.GearKinematics", out_dir=out, modelica_dir=library)
    mtime = first.stat().st_mtime_ns
    source = library / "DCT" / "Examples" / "GearKinematics.mo"
    source.write_text(source.read_text().replace("ratio=3.5", "ratio=4.0"))
    second = build_fmu("DCT.Examples.GearKinematics", out_dir=out, modelica_dir=library)
    assert second.stat().st_mtime_ns != mtime


def _broken_library(tmp_path, replacement: str):
    """A copy of the library with the GearKinematics line `source.tau = tau_in;` replaced;
    returns the library and the 1-based line number."""
    library = tmp_path / "modelica"
    shutil.copytree(MODELICA_DIR, library)
    source = library / "DCT" / "Examples" / "GearKinematics.mo"
    lines = source.read_text().splitlines()
    broken = next(i for i, line in enumerate(lines) if "source.tau = tau_in;" in line)
    lines[broken] = replacement
    source.write_text("\n".join(lines) + "\n")
    return library, broken + 1


def test_modelica_error_names_file_and_line(tmp_path):
    library, line = _broken_library(tmp_path, "  source.tau = tau_in +;")
    with pytest.raises(BuildError, match=rf"GearKinematics\.mo:{line}:\d+: Modelica error"):
        build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path / "build", modelica_dir=library)


def test_unknown_model_is_reported(tmp_path):
    with pytest.raises(BuildError, match="no file"):
        build_fmu("DCT.Examples.NoSuchModel", out_dir=tmp_path)


def test_missing_compiler_says_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", "no-such-cc")
    assert main(["build", "DCT.Examples.GearKinematics", "--force"]) == 2
    assert "apt-get install gcc" in capsys.readouterr().err


def test_cli_prints_the_fmu_path(capsys):
    assert main(["build", "DCT.Examples.GearKinematics"]) == 0
    assert capsys.readouterr().out.strip().endswith("GearKinematics.fmu")


def test_build_is_reproducible(tmp_path):
    first = build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path / "a", force=True).read_bytes()
    second = build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path / "b", force=True).read_bytes()
    assert first == second


def test_an_undefined_name_is_reported_with_file_and_line(tmp_path):
    library, line = _broken_library(tmp_path, "  source.tau = tau_inn;")
    expected = rf"GearKinematics\.mo:{line}:\d+: Modelica error: unresolved reference 'tau_inn'"
    with pytest.raises(BuildError, match=expected):
        build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path / "build", modelica_dir=library)


def test_a_model_without_units_has_a_valid_description(tmp_path):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    library = tmp_path / "modelica" / "Plain"
    library.mkdir(parents=True)
    (library / "package.mo").write_text('package Plain "Models without units"\nend Plain;\n')
    (library / "Decay.mo").write_text(
        'within Plain;\nmodel Decay "First-order decay, no units anywhere"\n'
        '  parameter Real k = 2 "Rate";\n  input Real u "Input";\n'
        '  Real x(start=1) "State";\n  output Real y "Output";\n'
        'equation\n  der(x) = -k*x + u;\n  y = x + u;\nend Decay;\n')
    path = build_fmu("Plain.Decay", out_dir=tmp_path / "build", modelica_dir=tmp_path / "modelica")
    assert validate_fmu(str(path)) == []
    description = read_model_description(str(path))
    assert description.unitDefinitions == []
    (output,) = description.outputs
    assert {d.name for d in output.dependencies} == {"x", "u"}  # through the state and directly


def test_a_damaged_fmu_is_built_again_with_a_message(tmp_path, capsys):
    path = build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path)
    good = path.read_bytes()
    for damage in (good[: len(good) // 2], b"", b"PK\x03\x04 not an fmu"):
        path.write_bytes(damage)
        capsys.readouterr()
        assert build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path) == path
        assert "damaged" in capsys.readouterr().err
        with zipfile.ZipFile(path) as archive:
            assert "modelDescription.xml" in archive.namelist()
        assert path.read_bytes() == good  # the build is reproducible: the same FMU again


def test_the_work_folders_of_killed_builds_are_removed_and_live_ones_kept(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    killed = tmp_path / f"GearKinematics-{dead.pid}-abcd1234"
    old_style = tmp_path / "GearKinematics-k2j3h4g5"
    running = tmp_path / f"GearKinematics-{os.getpid()}-efgh5678"
    for folder in (killed, old_style, running):
        (folder / "binaries").mkdir(parents=True)
    build_fmu("DCT.Examples.GearKinematics", out_dir=tmp_path, force=True)
    assert not killed.exists() and not old_style.exists() and running.exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == [running.name]
