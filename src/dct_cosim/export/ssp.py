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

import dataclasses
import io
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

from fmpy import read_model_description

from dct_cosim.contract import OUTPUTS
from dct_cosim.files import write_atomic
from dct_cosim.inputs.scenario import Scenario, load_scenario
from dct_cosim.inputs.vehicle import load_vehicle
from dct_cosim.plants.build import add_member
from dct_cosim.resources import SCENARIO_DIR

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


def _component(name: str, fmu_path: Path, parameter_set: str | None) -> list[str]:
    """An SSD component: the FMU in `resources/`, its connectors, its parameter set if it has one."""
    lines = [f'      <ssd:Component name="{name}" source="resources/{fmu_path.name}" '
             'type="application/x-fmu-sharedlibrary">',
             "        <ssd:Connectors>", *_connectors(fmu_path), "        </ssd:Connectors>"]
    if parameter_set is not None:
        lines += ["        <ssd:ParameterBindings>",
                  f'          <ssd:ParameterBinding source="resources/{parameter_set}.ssv"/>',
                  "        </ssd:ParameterBindings>"]
    return lines + ["      </ssd:Component>"]


def _system(name: str, description: str, components: list[str], connections: Sequence[tuple[str, str, str, str]],
            step_s: float, stop_s: float) -> str:
    """SystemStructure text of the components, connected (start element, connector, end element,
    connector), with a default experiment of fixed steps."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription {NAMESPACES} name={quoteattr(name)} version="1.0">',
             f"  <ssd:System name={quoteattr(name)} description={quoteattr(description)}>",
             "    <ssd:Elements>", *components, "    </ssd:Elements>"]
    if connections:
        lines.append("    <ssd:Connections>")
        lines += [f'      <ssd:Connection startElement="{a}" startConnector="{x}" endElement="{b}" endConnector="{y}"/>'
                  for a, x, b, y in connections]
        lines.append("    </ssd:Connections>")
    lines += ["  </ssd:System>",
              f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_s!r}">',
              "    <ssd:Annotations>",
              '      <ssc:Annotation type="com.opensimulationplatform">',
              f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step_s!r}"/></osp:Algorithm>',
              "      </ssc:Annotation>",
              "    </ssd:Annotations>",
              "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>",
              ""]
    return "\n".join(lines)


def system_description(fmu_path: Path, parameter_set: str) -> str:
    """SystemStructure text: the FMU as component `plant`, bound to `resources/<parameter_set>.ssv`."""
    return _system("DCT", f"Dual clutch transmission driveline ({fmu_path.stem}), vehicle {parameter_set}",
                   _component("plant", fmu_path, parameter_set), [], STEP_S, STOP_S)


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
    """Write the SSP archive `out` for the FMU and the vehicle files (default: those of
    scenarios/vehicles whose driveline the FMU is)."""
    fmu_path = Path(fmu_path)
    model = read_model_description(str(fmu_path)).modelName
    if vehicles:
        vehicles = [Path(v) for v in vehicles]
        for vehicle in vehicles:
            driveline = load_vehicle(vehicle).gearbox.model
            if driveline != model:
                raise ValueError(f"{vehicle}: key 'vehicle.driveline': the vehicle has a {driveline}, the FMU "
                                 f"{fmu_path.name} is a {model}")
    else:
        vehicles = [v for v in sorted((SCENARIO_DIR / "vehicles").glob("*.toml"))
                    if load_vehicle(v).gearbox.model == model]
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


def closed_loop_connections() -> list[tuple[str, str, str, str]]:
    """Driver -> controller -> plant -> controller and driver: every signal of the contract by its name."""
    from dct_cosim.export.slaves import CONTROLLER_OUTPUTS, DRIVER_SIGNALS

    connections = [("driver", name, "controller", name) for name in DRIVER_SIGNALS]
    connections.append(("driver", "grade", "plant", "grade"))
    connections += [("plant", name, "controller", name) for name in OUTPUTS]
    connections.append(("plant", "vehicle_speed", "driver", "vehicle_speed"))
    connections += [("controller", name, "plant", name) for name in CONTROLLER_OUTPUTS]
    return connections


def plant_start(scenario: Scenario, fmu_path: Path) -> dict[str, float]:
    """The plant's parameters and the states of the scenario's settled start as a parallel (Jacobi)
    master starts it: what the closed-loop system binds to its plant."""
    from dct_cosim.cosim.master import make_plant, run

    with make_plant(fmu_path) as plant:
        start = run(dataclasses.replace(scenario, duration_s=scenario.step_s), plant=plant, progress=False,
                    coupling="jacobi")
    return {**scenario.parameters, **start.start_values}


def write_closed_loop_ssp(scenario_path: Path, fmu_path: Path, out: Path) -> Path:
    """Write `out`, the whole car as an SSP: the plant FMU, the scenario's controller and driver
    exported as FMUs, all connected, the plant bound to the scenario's vehicle and settled start,
    a default experiment of the scenario's step and duration."""
    from dct_cosim.export import export_blocks

    scenario_path, fmu_path = Path(scenario_path), Path(fmu_path)
    out = _ssp_target(Path(out), [fmu_path, scenario_path])
    scenario = load_scenario(scenario_path)
    with tempfile.TemporaryDirectory(prefix="dct-cosim-ssp-") as work:
        blocks = export_blocks(scenario_path, work)
        set_name = f"{scenario.name}_start"
        components = [*_component("plant", fmu_path, set_name), *_component("controller", blocks["Controller"], None),
                      *_component("driver", blocks["Driver"], None)]
        text = _system("DCT", f"Dual clutch transmission, closed loop: scenario {scenario.name}", components,
                       closed_loop_connections(), scenario.step_s, scenario.duration_s)
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w") as archive:
            add_member(archive, "SystemStructure.ssd", text.encode())
            for path in (fmu_path, blocks["Controller"], blocks["Driver"]):
                add_member(archive, f"resources/{path.name}", path.read_bytes())
            add_member(archive, f"resources/{set_name}.ssv",
                       parameter_values(set_name, plant_start(scenario, fmu_path), scenario.path).encode())
    write_atomic(out, buffer.getvalue())
    return out
