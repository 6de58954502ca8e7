"""Python blocks exported as FMI 2.0 Co-Simulation FMUs (pythonfmu): the controller and the driver,
each with its scenario inside (`export_blocks` writes `Controller.fmu` and `Driver.fmu`), and the
paper-equation reference plant behind the Driveline's contract (`export_reference_plant`).
Each carries the Driveline's modelDescription it was made for (its contract and units)."""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

from dct_cosim.files import write_atomic

BLOCKS = {"Controller": "ControllerSlave", "Driver": "DriverSlave"}  # FMU file stem -> slave class
GENERATOR = "PythonFMU"


def _writable(target: Path) -> None:
    """A block FMU is written over only where one made by this command is."""
    if target.is_dir():
        raise ValueError(f"--out: {target} is a folder")
    if target.exists():
        try:
            with zipfile.ZipFile(target) as archive:
                made_here = GENERATOR.encode() in archive.read("modelDescription.xml")
        except (zipfile.BadZipFile, KeyError, OSError):
            made_here = False
        if not made_here:
            raise ValueError(f"--out: {target} exists and is no exported dct-cosim block; not written over")


# pythonfmu 0.7.0's fmi2Instantiate (findClass in PySlaveInstance.cpp) releases the namespace of the
# block's module once more than it holds it (Py_DECREF of PyModule_GetDict's borrowed reference): a
# module that holds nothing else of its namespace has it freed by the first instance, and the
# second fmi2Instantiate in the process reads freed memory (SIGSEGV). The block's module gives the
# reference back as each instance is made, so any number of instances share one process.
RELEASES_NAMESPACE = {"0.7.0"}
_RETURN_NAMESPACE = """
    def __init__(self, **kwargs):
        # this module's namespace, released once more than held by the fmi2Instantiate of
        # pythonfmu {version}, which this FMU's binary is: the reference given back
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
        super().__init__(**kwargs)
"""


def block_module(name: str, slave: str, pythonfmu_version: str) -> str:
    """The source of the module pythonfmu builds into a block's FMU: the class `DCT<name>(<slave>)`."""
    head = f'"""dct-cosim {name} block (see dct_cosim.export.slaves)."""\n\n'
    if pythonfmu_version not in RELEASES_NAMESPACE:
        return head + f"from dct_cosim.export.slaves import {slave}\n\n\nclass DCT{name}({slave}):\n    pass\n"
    return (head + f"import ctypes\n\nfrom dct_cosim.export.slaves import {slave}\n\n\nclass DCT{name}({slave}):"
            + _RETURN_NAMESPACE.format(version=pythonfmu_version))


def _build(name: str, slave: str, work: Path, project: list[Path], target: Path) -> Path:
    """pythonfmu's build of the class `DCT<name>(<slave>)` with the `project` folders as resources,
    written to `target` whole or not at all."""
    from pythonfmu import FmuBuilder, __version__

    script = work / f"dct_{name.lower()}.py"
    script.write_text(block_module(name, slave, __version__))
    built = FmuBuilder.build_FMU(script, dest=work / f"{name}.fmu", project_files=project)
    target.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(target, Path(built).read_bytes())
    return target


def _driveline(work: Path, fmu_path: Path | None) -> Path:
    """A folder `driveline` in `work` holding the Driveline's modelDescription.xml."""
    from dct_cosim.plants.build import build_fmu

    folder = work / "driveline"
    folder.mkdir()
    with zipfile.ZipFile(fmu_path or build_fmu()) as archive:
        (folder / "modelDescription.xml").write_bytes(archive.read("modelDescription.xml"))
    return folder


def export_blocks(scenario_path: Path | str, out_dir: Path | str, fmu_path: Path | None = None) -> dict[str, Path]:
    """Write `Controller.fmu` and `Driver.fmu` for the scenario into `out_dir`, made for the
    Driveline FMU `fmu_path` (default: the one built here); their paths by block name."""
    from dct_cosim.export.embed import embed_scenario

    out = Path(out_dir)
    targets = {name: out / f"{name}.fmu" for name in BLOCKS}
    for target in targets.values():
        _writable(target)
    with tempfile.TemporaryDirectory(prefix="dct-cosim-export-") as folder:
        work = Path(folder)
        embed_scenario(scenario_path, work / "scenario")
        project = [work / "scenario", _driveline(work, fmu_path)]
        return {name: _build(name, slave, work, project, targets[name]) for name, slave in BLOCKS.items()}


def export_reference_plant(out: Path | str, fmu_path: Path | None = None) -> Path:
    """Write the reference plant FMU `out` (a .fmu), with the contract of the Driveline FMU `fmu_path`."""
    target = Path(out)
    if target.suffix != ".fmu":
        raise ValueError(f"--out {out}: an FMU's name ends in .fmu")
    _writable(target)
    with tempfile.TemporaryDirectory(prefix="dct-cosim-export-") as folder:
        work = Path(folder)
        return _build("ReferencePlant", "ReferencePlantSlave", work, [_driveline(work, fmu_path)], target)
