"""The SSP package: a system description per vehicle variant, run by libcosim's SSP loader."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ElementTree
import zipfile

import pytest
from fmpy import read_model_description

from dct_cosim.cli import main
from dct_cosim.export.ssp import write_ssp
from dct_cosim.inputs.vehicle import load_vehicle
from dct_cosim.resources import SCENARIO_DIR

FOCUS = SCENARIO_DIR / "vehicles" / "focus.toml"
SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"


@pytest.fixture(scope="module")
def package(fmu, tmp_path_factory):
    """An SSP of the FMU with the case-study car and a heavier variant of it (2200 kg)."""
    folder = tmp_path_factory.mktemp("ssp")
    heavy = folder / "focus_heavy.toml"
    heavy.write_text(re.sub(r'(?m)^"vehicle\.m" = .*$', '"vehicle.m" = 2200.0', FOCUS.read_text()))
    assert load_vehicle(heavy).parameters["vehicle.m"] == 2200.0
    return write_ssp(fmu(), folder / "Driveline.ssp", [FOCUS, heavy]), folder


def test_the_archive_describes_the_fmu_and_each_vehicle(fmu, package):
    path, _ = package
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
        assert {"SystemStructure.ssd", "focus.ssd", "focus_heavy.ssd", "resources/Driveline.fmu",
                "resources/focus.ssv", "resources/focus_heavy.ssv"} <= names
        system = ElementTree.fromstring(archive.read("SystemStructure.ssd"))
        heavy = ElementTree.fromstring(archive.read("resources/focus_heavy.ssv"))
    variables = {v.name: v for v in read_model_description(str(fmu())).modelVariables}
    connectors = system.findall(f".//{SSD}Connector")
    exposed = {name for name, v in variables.items() if v.causality in ("input", "output")}
    assert {c.get("name") for c in connectors} == exposed
    assert all(variables[c.get("name")].causality == c.get("kind") for c in connectors)
    (binding,) = system.findall(f".//{SSD}ParameterBinding")
    assert binding.get("source") == "resources/focus.ssv"  # the first vehicle is the default
    parameters = {p.get("name"): float(p.find(f"{SSV}Real").get("value")) for p in heavy.iter(f"{SSV}Parameter")}
    assert parameters == load_vehicle(package[1] / "focus_heavy.toml").parameters
    assert all(variables[name].causality == "parameter" for name in parameters)


def _launch_in_libcosim(ssd: str, fmu_path) -> tuple[float, float]:
    """Two seconds of a clutch launch in 1st in libcosim; the vehicle mass and speed it ends with."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    refs = {v.name: v.valueReference for v in read_model_description(str(fmu_path)).modelVariables}
    execution = CosimExecution.from_ssp_file(ssd)  # the step size comes from the SSD's default experiment
    plant = execution.slave_index_from_instance_name("plant")
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    override.slave_real_values(plant, [refs["throttle"], refs["clutch1_capacity"]], [0.3, 150.0])
    override.slave_integer_values(plant, [refs["gear_odd"]], [1])
    for _ in range(2000):
        execution.step()
    assert execution.status().current_time == 2_000_000_000  # 2000 steps of 1 ms
    mass, speed = observer.last_real_values(plant, [refs["vehicle.m"], refs["vehicle_speed"]])
    return mass, speed


def test_libcosim_runs_the_package_with_the_parameter_set_of_each_vehicle(fmu, package):
    path, folder = package
    default_mass, default_speed = _launch_in_libcosim(str(path), fmu())
    with zipfile.ZipFile(path) as archive:
        archive.extractall(folder / "unpacked")
    heavy_mass, heavy_speed = _launch_in_libcosim(str(folder / "unpacked" / "focus_heavy.ssd"), fmu())
    assert (default_mass, heavy_mass) == (1400.0, 2200.0)
    # the same launch torque moves the heavier car more slowly: a = F / m, roughly
    assert 0.5 < heavy_speed / default_speed < 0.8


def test_the_ssp_command_writes_the_package_and_names_a_missing_vehicle_file(tmp_path, capsys, fmu):
    fmu()
    out = tmp_path / "Driveline.ssp"
    assert main(["ssp", "--out", str(out)]) == 0
    with zipfile.ZipFile(out) as archive:
        assert {"SystemStructure.ssd", "resources/focus.ssv"} <= set(archive.namelist())
    missing = tmp_path / "no_such_car.toml"
    assert main(["ssp", "--vehicle", str(missing), "--out", str(tmp_path / "other.ssp")]) == 2
    assert str(missing) in capsys.readouterr().err
    assert not (tmp_path / "other.ssp").exists()  # nothing half-written


def test_the_ssp_command_writes_over_no_input_and_no_other_file(tmp_path, capsys, fmu):
    vehicle = tmp_path / "my.toml"
    vehicle.write_bytes(FOCUS.read_bytes())
    scenario = tmp_path / "upshift.toml"
    scenario.write_text('name = "x"\n')
    folder = tmp_path / "folder.ssp"
    folder.mkdir()
    before = {path: path.read_bytes() for path in (vehicle, scenario, fmu())}
    for out, why in ((vehicle, "an SSP archive's name ends in .ssp"), (scenario, "ends in .ssp"),
                     (fmu(), "ends in .ssp"), (folder, "is a folder")):
        capsys.readouterr()
        assert main(["ssp", "--vehicle", str(vehicle), "--out", str(out)]) == 2
        assert why in capsys.readouterr().err
    other = tmp_path / "other.ssp"
    other.write_text("my notes")
    assert main(["ssp", "--vehicle", str(vehicle), "--out", str(other)]) == 2
    assert "exists and is no SSP archive" in capsys.readouterr().err
    assert other.read_text() == "my notes"
    assert all(path.read_bytes() == data for path, data in before.items())
    # a link to an archive elsewhere is written through: the link stays, its target is the new one
    elsewhere = tmp_path / "disk" / "car.ssp"
    elsewhere.parent.mkdir()
    assert main(["ssp", "--vehicle", str(vehicle), "--out", str(elsewhere)]) == 0
    link = tmp_path / "car.ssp"
    link.symlink_to(elsewhere)
    elsewhere.write_bytes(b"")  # (an empty file is no archive: refused even through the link)
    assert main(["ssp", "--vehicle", str(vehicle), "--out", str(link)]) == 2
    assert main(["ssp", "--vehicle", str(tmp_path / "my.toml"), "--out", str(tmp_path / "disk" / "new.ssp")]) == 0
    (tmp_path / "disk" / "new.ssp").replace(elsewhere)
    assert main(["ssp", "--vehicle", str(vehicle), "--out", str(link)]) == 0
    assert link.is_symlink() and zipfile.is_zipfile(elsewhere)


def test_a_vehicle_parameter_the_model_lacks_is_named_not_packed(tmp_path, capsys, fmu):
    fmu()
    vehicle = tmp_path / "typo.toml"
    vehicle.write_text(FOCUS.read_text().replace('"vehicle.c_d" =', '"vehicle.cd" ='))
    out = tmp_path / "typo.ssp"
    assert main(["ssp", "--vehicle", str(vehicle), "--out", str(out)]) == 2
    assert "typo.toml: key 'vehicle.cd': the model Driveline.fmu has no tunable parameter" in capsys.readouterr().err
    assert not out.exists()
