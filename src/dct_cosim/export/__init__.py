"""The controller and the driver exported as FMI 2.0 Co-Simulation FMUs (pythonfmu), each with
its scenario inside: `export_blocks` writes `Controller.fmu` and `Driver.fmu`."""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

from dct_cosim.results import write_atomic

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


def export_blocks(scenario_path: Path | str, out_dir: Path | str) -> dict[str, Path]:
    """Write `Controller.fmu` and `Driver.fmu` for the scenario into `out_dir`; their paths by block name."""
    from pythonfmu import FmuBuilder

    from dct_cosim.export.embed import embed_scenario

    out = Path(out_dir)
    targets = {name: out / f"{name}.fmu" for name in BLOCKS}
    for target in targets.values():
        _writable(target)
    with tempfile.TemporaryDirectory(prefix="dct-cosim-export-") as work:
        folder = Path(work) / "scenario"
        embed_scenario(scenario_path, folder)
        for name, slave in BLOCKS.items():
            script = Path(work) / f"dct_{name.lower()}.py"
            script.write_text(f'"""dct-cosim {name.lower()} block (see dct_cosim.export.slaves)."""\n\n'
                              f"from dct_cosim.export.slaves import {slave}\n\n\n"
                              f"class DCT{name}({slave}):\n    pass\n")
            built = FmuBuilder.build_FMU(script, dest=Path(work) / f"{name}.fmu", project_files=[folder])
            out.mkdir(parents=True, exist_ok=True)
            write_atomic(targets[name], Path(built).read_bytes())
    return targets
