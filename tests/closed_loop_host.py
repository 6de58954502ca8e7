"""Run a closed-loop SSP (plant, controller, driver) in one importer and save the plant's outputs
at every communication point: `python closed_loop_host.py IMPORTER SSP STEPS OUT.npy [NAME=VALUE ...]`
(controller parameters), IMPORTER one of fmpy, fmpy-twice, libcosim, libcosim+states and ecos.

`fmpy-twice` runs two of the same system in one process, stepped in turn from one unpacked
copy of each FMU, and fails unless both give the same outputs (two instances of each block in one
interpreter). A process of its own for each run: libcosim's teardown of a pythonfmu FMU while
the interpreter finalises has ended the process with SIGABRT.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from dct_cosim.contract import INTEGER_INPUTS, OUTPUTS
from dct_cosim.export.slaves import CONTROLLER_OUTPUTS, DRIVER_SIGNALS
from dct_cosim.export.ssp import closed_loop_connections


def _unpack(ssp: Path, folder: Path) -> tuple[dict[str, Path], dict[str, float], float]:
    """The component FMUs by name, the plant's parameter set and the base step of the package."""
    with zipfile.ZipFile(ssp) as archive:
        archive.extractall(folder)
    text = (folder / "SystemStructure.ssd").read_text()
    fmus = {name: folder / source for name, source in re.findall(r'<ssd:Component name="(\w+)" source="([^"]+)"', text)}
    step = float(re.search(r'baseStepSize="([^"]+)"', text).group(1))
    values = next((folder / "resources").glob("*.ssv")).read_text()
    start = {n: float(v) for n, v in re.findall(r'name="([^"]+)"><ssv:Real value="([^"]+)"', values)}
    return fmus, start, step


class _Slave:
    def __init__(self, path: Path, name: str, unzipped: str) -> None:
        description = read_model_description(str(path))
        self.refs = {v.name: v.valueReference for v in description.modelVariables}
        self.types = {v.name: v.type for v in description.modelVariables}
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=True)  # the blocks' messages on stdout (fmpy's logger prints them)

    def get(self, names) -> list:
        return [self.fmu.getInteger([self.refs[n]])[0] if self.types[n] == "Integer"
                else self.fmu.getReal([self.refs[n]])[0] for n in names]

    def set(self, names, values) -> None:
        for name, value in zip(names, values, strict=True):
            if self.types[name] == "Integer":
                self.fmu.setInteger([self.refs[name]], [int(value)])
            else:
                self.fmu.setReal([self.refs[name]], [float(value)])


class _JacobiSystem:
    """The three FMUs coupled in a parallel (Jacobi) master written with fmpy: all step, then the
    outputs are passed on (read before any input is set: the plant's clutch torques follow their
    capacity inputs at once)."""

    def __init__(self, fmus, unzipped, start, parameters, suffix: str = "") -> None:
        self.plant, self.controller, self.driver = (_Slave(fmus[name], name + suffix, unzipped[name])
                                                    for name in ("plant", "controller", "driver"))
        self.slaves = (self.plant, self.controller, self.driver)
        for slave in self.slaves:
            slave.fmu.setupExperiment(startTime=0.0)
            slave.fmu.enterInitializationMode()
        self.plant.set(list(start), list(start.values()))
        self.controller.set(list(parameters), list(parameters.values()))
        self.transfer()
        for slave in self.slaves:
            slave.fmu.exitInitializationMode()

    def transfer(self) -> list[float]:
        plant, controller, driver = self.slaves
        measured, pedals, commands = plant.get(OUTPUTS), driver.get(DRIVER_SIGNALS), controller.get(CONTROLLER_OUTPUTS)
        controller.set(OUTPUTS, measured)
        controller.set(DRIVER_SIGNALS, pedals)
        driver.set(["vehicle_speed"], [measured[OUTPUTS.index("vehicle_speed")]])
        plant.set(CONTROLLER_OUTPUTS, commands)
        plant.set(["grade"], [pedals[DRIVER_SIGNALS.index("grade")]])
        return measured

    def step(self, t: float, step: float) -> list[float]:
        for slave in self.slaves:
            slave.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        return self.transfer()


def run_fmpy(fmus, start, step, steps, parameters, copies: int = 1) -> np.ndarray:
    """The plant's outputs of `copies` systems in this process (from one unpacked copy of each
    FMU) stepped in turn; an AssertionError unless every copy gives the first's."""
    unzipped = {name: extract(str(path)) for name, path in fmus.items()}
    systems = [_JacobiSystem(fmus, unzipped, start, parameters, suffix=f"_{k}" if k else "") for k in range(copies)]
    rows = [[system.transfer() for system in systems]]
    t = 0.0
    for _ in range(steps):
        rows.append([system.step(t, step) for system in systems])
        t += step
    table = np.array(rows)
    for k in range(1, copies):
        assert np.array_equal(table[:, k], table[:, 0]), f"copy {k} of the system differs from the first"
    return table[:, 0]


def run_libcosim(ssp: Path, fmus, start, steps: int, parameters, states: bool) -> np.ndarray:
    """libcosim's SSP loader; with `states`, the plant's start states of the parameter set set as
    initial values too (the loader skips a variable that is no parameter or input, warning
    "Non-input causality")."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    execution = CosimExecution.from_ssp_file(str(ssp))  # the step and the plant's parameter set from the package
    if states:
        plant = execution.slave_index_from_instance_name("plant")
        variables = read_model_description(str(fmus["plant"])).modelVariables
        for variable in variables:
            if variable.name in start and variable.causality == "local":
                execution.real_initial_value(plant, variable.valueReference, start[variable.name])
    controller = execution.slave_index_from_instance_name("controller")
    refs = {v.name: v.valueReference for v in read_model_description(str(fmus["controller"])).modelVariables}
    for name, value in parameters.items():
        execution.real_initial_value(controller, refs[name], value)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    plant = execution.slave_index_from_instance_name("plant")
    refs = {v.name: v.valueReference for v in read_model_description(str(fmus["plant"])).modelVariables}
    outputs = [refs[name] for name in OUTPUTS]
    rows = [observer.last_real_values(plant, outputs)]
    for _ in range(steps):
        execution.step()
        rows.append(observer.last_real_values(plant, outputs))
    return np.array(rows)


def run_ecos(fmus, start, step, steps, parameters) -> np.ndarray:
    import ecospy

    structure = ecospy.EcosSimulationStructure()
    for name, path in fmus.items():
        structure.add_model(name, str(path))
    for a, source, b, sink in closed_loop_connections():
        connect = structure.make_int_connection if source in INTEGER_INPUTS else structure.make_real_connection
        connect(f"{a}::{source}", f"{b}::{sink}")
    structure.add_parameter_set("start", {**{f"plant::{n}": v for n, v in start.items()},
                                          **{f"controller::{n}": v for n, v in parameters.items()}})
    simulation = ecospy.EcosSimulation(structure=structure, step_size=step)
    simulation.init(parameter_set="start")
    rows = [[simulation.get_real(f"plant::{name}") for name in OUTPUTS]]
    for _ in range(steps):
        simulation.step(1)
        rows.append([simulation.get_real(f"plant::{name}") for name in OUTPUTS])
    simulation.terminate()
    return np.array(rows)


def main(argv: list[str]) -> None:
    importer, ssp, steps, out = argv[0], Path(argv[1]), int(argv[2]), Path(argv[3])
    parameters = {key: float(value) for key, _, value in (item.partition("=") for item in argv[4:])}
    with tempfile.TemporaryDirectory() as folder:
        fmus, start, step = _unpack(ssp, Path(folder))
        if importer in ("fmpy", "fmpy-twice"):
            rows = run_fmpy(fmus, start, step, steps, parameters, copies=2 if importer == "fmpy-twice" else 1)
        elif importer.startswith("libcosim"):
            rows = run_libcosim(ssp, fmus, start, steps, parameters, states=importer == "libcosim+states")
        else:
            rows = run_ecos(fmus, start, step, steps, parameters)
    np.save(out, rows)


if __name__ == "__main__":
    main(sys.argv[1:])
    # the outputs are saved: leave without unloading the FMUs (a pythonfmu FMU unloaded by
    # libcosim's teardown while this interpreter finalises has ended the process with SIGABRT)
    sys.stdout.flush()
    os._exit(0)
