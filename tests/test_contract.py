"""The plant's contract read from a modelDescription: the project's FMU offers it, and a plant
FMU that does not is refused before any run, with every variable at fault named."""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest

from dct_cosim.cli import main
from dct_cosim.contract import INPUTS, INTEGER_INPUTS, OUTPUTS, ContractError, read_contract
from dct_cosim.resources import SCENARIO_DIR


def _variant(source, target, edit) -> None:
    """A copy of the FMU `source` whose modelDescription.xml `edit` has changed."""
    with zipfile.ZipFile(source) as fmu, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for item in fmu.infolist():
            data = fmu.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            out.writestr(item.filename, data)


def _retype(xml: str, name: str, old: str, new: str) -> str:
    match = re.search(rf'<ScalarVariable[^>]*name="{name}"[^>]*>\s*<{old}', xml)
    return xml[:match.end() - len(old)] + new + xml[match.end():]


def test_the_driveline_offers_the_contract_with_its_units_and_types(fmu):
    contract = read_contract(fmu())
    assert set(contract.ports) == set(INPUTS) | set(OUTPUTS)
    assert {name for name, port in contract.ports.items() if port.type == "Integer"} == INTEGER_INPUTS
    assert contract.unit("engine_speed") == "rad/s" and contract.unit("clutch1_capacity") == "N.m"
    assert contract.unit("vehicle_speed") == "m/s" and contract.unit("fuel_mass") == "kg"
    assert contract.unit("throttle") == "1"  # no unit declared: dimensionless
    assert contract.parameters["engine.V_manifold"] == pytest.approx(2.4e-3)


def test_a_plant_without_the_contract_is_refused_naming_every_variable_at_fault(fmu, tmp_path):
    bad = tmp_path / "bad.fmu"

    def edit(xml: str) -> str:
        xml = xml.replace('name="engine_speed"', 'name="engineSpeed"')  # misnamed
        xml = _retype(xml, "gear_odd", "Integer", "Real")  # mistyped
        return xml.replace('name="grade"', 'name="road_grade"')  # missing
    _variant(fmu(), bad, edit)
    with pytest.raises(ContractError) as error:
        read_contract(bad)
    message = str(error.value)
    assert "no output 'engine_speed' (it has 'engineSpeed')" in message
    assert "input 'gear_odd' is Real, expected Integer" in message
    assert "no input 'grade'" in message


def test_run_takes_a_plant_fmu_by_its_path_and_refuses_one_without_the_contract(fmu, tmp_path, capsys):
    # a copy of the project's FMU under another name runs as the project's own, to the bit: the
    # --plant path adds nothing of its own (a plant that is really another, the paper's equations
    # exported as an FMU, is test_closed_loop's test_the_reference_plant_as_an_fmu_runs_as_it_does_in_process)
    scenario = str(SCENARIO_DIR / "upshift_1_2_short.toml")
    copy = tmp_path / "their_plant.fmu"
    _variant(fmu(), copy, lambda xml: xml)
    assert main(["run", scenario, "--plant", str(copy), "--out", str(tmp_path / "theirs"), "--no-plots",
                 "--quiet"]) == 0
    assert main(["run", scenario, "--out", str(tmp_path / "ours"), "--no-plots", "--quiet"]) == 0
    theirs, ours = np.load(tmp_path / "theirs" / "timeseries.npz"), np.load(tmp_path / "ours" / "timeseries.npz")
    assert all(np.array_equal(theirs[name], ours[name]) for name in OUTPUTS)  # the same FMU: the same run
    renamed = tmp_path / "renamed.fmu"
    _variant(fmu(), renamed, lambda xml: xml.replace('name="clutch2_torque"', 'name="clutch2Torque"'))
    capsys.readouterr()
    assert main(["run", scenario, "--plant", str(renamed), "--out", str(tmp_path / "refused"), "--quiet"]) == 2
    assert "no output 'clutch2_torque' (it has 'clutch2Torque')" in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()  # refused before the run: nothing written
    assert main(["run", scenario, "--plant", str(tmp_path / "none.fmu"), "--quiet"]) == 2
    assert "no such FMU file" in capsys.readouterr().err
