"""Package the Driveline FMU as an SSP 1.0 system (System Structure and Parameterization).

The `.ssp` archive holds `SystemStructure.ssd` (one component, `plant`, the FMU in
`resources/`, with a connector per input and output, and a default experiment of 1 ms steps,
also as the Open Simulation Platform's fixed-step annotation) and one parameter set `.ssv`
per vehicle file, named after the file: every [plant] value of the vehicle. The first vehicle
is bound in `SystemStructure.ssd`; each vehicle also has its own `<vehicle>.ssd` binding its
set, for tools that load one system description per variant (libcosim applies the first
binding of a component).
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

from fmpy import read_model_description

from dct_cosim.build import add_member
from dct_cosim.results import write_atomic
from dct_cosim.scenario import SCENARIO_DIR, load_vehicle

NAMESPACES = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
              'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
              'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
              'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"')
STEP_S = 1e-3
STOP_S = 10.0


def _connectors(fmu_path: Path) -> list[str]:
    """An SSD connector per FMU input and output, typed as in the FMU."""
    lines = []
    for variable in read_model_description(str(fmu_path)).modelVariables:
        if variable.causality in ("input", "output"):
            unit = f" unit={quoteattr(variable.unit)}" if variable.type == "Real" and variable.unit else ""
            lines.append(f'          <ssd:Connector name={quoteattr(variable.name)} kind="{variable.causality}">'
                         f'<ssc:{variable.type}{unit}/></ssd:Connector>')
    return lines


def system_description(fmu_path: Path, parameter_set: str) -> str:
    """SystemStructure text: the FMU as component `plant`, bound to `resources/<parameter_set>.ssv`."""
    name = fmu_path.stem
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssd:SystemStructureDescription {NAMESPACES} name="DCT" version="1.0">',
        f'  <ssd:System name="DCT" description="Dual clutch transmission driveline ({name}), vehicle {parameter_set}">',
        "    <ssd:Elements>",
        f'      <ssd:Component name="plant" source="resources/{name}.fmu" type="application/x-fmu-sharedlibrary">',
        "        <ssd:Connectors>",
        *_connectors(fmu_path),
        "        </ssd:Connectors>",
        "        <ssd:ParameterBindings>",
        f'          <ssd:ParameterBinding source="resources/{parameter_set}.ssv"/>',
        "        </ssd:ParameterBindings>",
        "      </ssd:Component>",
        "    </ssd:Elements>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{STOP_S}">',
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="com.opensimulationplatform">',
        f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{STEP_S}"/></osp:Algorithm>',
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:DefaultExperiment>",
        "</ssd:SystemStructureDescription>",
        "",
    ])


def parameter_values(name: str, parameters: dict[str, float], source: Path) -> str:
    """ParameterValues text of one vehicle: its [plant] values as Real parameters."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
             f'version="1.0" name={quoteattr(name)}>',
             f"  <!-- from {source.name} -->",
             "  <ssv:Parameters>"]
    for key, value in parameters.items():
        lines.append(f'    <ssv:Parameter name={quoteattr(key)}><ssv:Real value="{float(value)!r}"/></ssv:Parameter>')
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""]
    return "\n".join(lines)


def _ssp_target(out: Path, inputs: Sequence[Path]) -> Path:
    """Where the archive goes, checked before anything is made: a symlink is written through to
    its target; never over one of the command's own inputs (the FMU, a vehicle file), a folder,
    or an existing file that is not an SSP archive (a zip with a SystemStructure.ssd)."""
    target = out.resolve()
    if out.suffix.lower() != ".ssp":
        raise ValueError(f"--out {out}: an SSP archive's name ends in .ssp")
    for source in inputs:
        if target == Path(source).resolve():
            raise ValueError(f"--out {out}: that is an input of this command ({source}); not written over")
    if target.is_dir():
        raise ValueError(f"--out {out}: is a folder")
    if target.exists():
        try:
            with zipfile.ZipFile(target) as archive:
                archive.getinfo("SystemStructure.ssd")
        except (zipfile.BadZipFile, KeyError, OSError):
            raise ValueError(f"--out {out}: exists and is no SSP archive; not written over") from None
    return target


def write_ssp(fmu_path: Path, out: Path, vehicles: Sequence[Path] | None = None) -> Path:
    """Write the SSP archive `out` for the FMU and the vehicle files (default: all of scenarios/vehicles)."""
    fmu_path = Path(fmu_path)
    vehicles = [Path(v) for v in (vehicles or sorted((SCENARIO_DIR / "vehicles").glob("*.toml")))]
    if not vehicles:
        raise ValueError("no vehicle files to make parameter sets of")
    out = _ssp_target(Path(out), [fmu_path, *vehicles])
    names = [vehicle.stem for vehicle in vehicles]
    if len(set(names)) != len(names):
        raise ValueError(f"vehicle files with the same name: {', '.join(str(v) for v in vehicles)}")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        add_member(archive, "SystemStructure.ssd", system_description(fmu_path, names[0]).encode())
        add_member(archive, f"resources/{fmu_path.name}", fmu_path.read_bytes())
        tunable = {v.name for v in read_model_description(str(fmu_path)).modelVariables
                   if v.causality == "parameter" and v.variability == "tunable"}
        for name, vehicle in zip(names, vehicles, strict=True):
            parameters = load_vehicle(vehicle).parameters
            unknown = sorted(set(parameters) - tunable)
            if unknown:  # as run refuses it: the parameter set would set what the model has not
                raise ValueError(f"{vehicle}: key {unknown[0]!r}: the model {fmu_path.name} has no tunable "
                                 f"parameter of that name" + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1
                                                             else ""))
            values = parameter_values(name, parameters, vehicle)
            add_member(archive, f"{name}.ssd", system_description(fmu_path, name).encode())
            add_member(archive, f"resources/{name}.ssv", values.encode())
    write_atomic(out, buffer.getvalue())
    return out
