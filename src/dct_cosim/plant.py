"""The driveline FMU as a plant: one fmpy FMU2Slave instance, value references resolved once.

Each communication step sets the Real inputs in one fmi2SetReal call and the gears in one
fmi2SetInteger, each only when the instance does not hold those values already, and reads all outputs
in one fmi2GetReal call, through ctypes buffers allocated once. The instance is reused across
runs through fmi2Reset.
"""

from __future__ import annotations

import ctypes
import itertools
import operator
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class PlantError(RuntimeError):
    """An FMI call failed; the message carries what the FMU logged."""


# fmpy's logger proxy (it formats the FMU's printf arguments) keeps one Python logger per
# process, so every plant installs the same one and it files each message under the instance
# that logged it: the instance names are unique.
_MESSAGES: dict[str, list[str]] = {}
_INSTANCES = itertools.count()


def _file_message(env, instance, status, category, message) -> None:
    label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
    name = instance.decode(errors="replace") if instance else ""
    _MESSAGES.setdefault(name, []).append(f"[{label}] {message.decode(errors='replace')}")


_LOGGER = fmi2CallbackLoggerTYPE(_file_message)


def _unconverted(function):
    """The C function behind a ctypes function, called without converting its arguments (they
    are ctypes objects already); returns the FMI status as an int."""
    unchecked = ctypes.CFUNCTYPE(ctypes.c_int)(ctypes.cast(function, ctypes.c_void_p).value)
    unchecked.argtypes = None
    return unchecked


def _picker(indices: Sequence[int]):
    """A function that takes the entries at `indices` from a sequence, as a tuple."""
    if not indices:
        return lambda values: ()
    if len(indices) == 1:
        return lambda values: (values[indices[0]],)
    return operator.itemgetter(*indices)


class FmuPlant:
    """A co-simulation plant over an FMI 2.0 Co-Simulation FMU."""

    def __init__(self, fmu_path: str | Path, inputs: Sequence[str], outputs: Sequence[str],
                 instance_name: str = "plant", tolerance: float | None = None, logging: bool = False) -> None:
        """`logging`: the FMU also logs what it does (its integration statistics when the
        instance is terminated, in `messages`), not only its errors and warnings."""
        self.fmu_path = Path(fmu_path)
        self.model_description = read_model_description(str(self.fmu_path))
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.inputs = list(inputs)
        self.outputs = list(outputs)
        self.tolerance = tolerance
        self.instance_name = f"{instance_name}-{next(_INSTANCES)}"
        self.messages: list[str] = _MESSAGES.setdefault(self.instance_name, [])
        for name in (*self.inputs, *self.outputs):
            if name not in self.variables:
                raise PlantError(f"{self.fmu_path.name}: no variable named {name!r}")
        for name in self.inputs:
            if self.variables[name].causality != "input":
                raise PlantError(f"{self.fmu_path.name}: {name!r} is not an input")
        # Real inputs go in one fmi2SetReal per step, Integer inputs (gear selections) in one
        # fmi2SetInteger
        self._real_inputs = [i for i, name in enumerate(self.inputs) if self.variables[name].type == "Real"]
        self._integer_inputs = [i for i, name in enumerate(self.inputs) if self.variables[name].type == "Integer"]
        if len(self._real_inputs) + len(self._integer_inputs) != len(self.inputs):
            raise PlantError(f"{self.fmu_path.name}: inputs must be Real or Integer variables")
        self._input_refs = (fmi2ValueReference * len(self._real_inputs))(
            *self._refs([self.inputs[i] for i in self._real_inputs]))
        self._integer_refs = (fmi2ValueReference * len(self._integer_inputs))(
            *self._refs([self.inputs[i] for i in self._integer_inputs]))
        self._output_refs = (fmi2ValueReference * len(self.outputs))(*self._refs(self.outputs))
        self._input_values = (fmi2Real * len(self._real_inputs))()
        self._integer_values = (fmi2Integer * len(self._integer_inputs))()
        self._output_values = (fmi2Real * len(self.outputs))()
        self._output_view = np.frombuffer(self._output_values, dtype=np.float64)  # read() returns copies
        self._unzip_dir = extract(str(self.fmu_path))
        self._callbacks = self._make_callbacks()
        self._fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=self._unzip_dir,
                              modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                              instanceName=self.instance_name)
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)
        self._fresh = True  # nothing called since fmi2Instantiate: no reset needed
        # the raw C functions for the per-step calls, their status checked here: fmpy's Python
        # wrapper, and even ctypes' conversion of each argument, cost more than the FMU's own
        # work at a 1 ms step, so the calls take arguments prepared once as ctypes objects
        functions = self._fmu._functions
        self._set_real = _unconverted(functions["fmi2SetReal"])
        self._set_integer = _unconverted(functions["fmi2SetInteger"])
        self._get_real = _unconverted(functions["fmi2GetReal"])
        self._do_step = _unconverted(functions["fmi2DoStep"])
        self._component = ctypes.c_void_p(self._fmu.component)
        self._counts = {name: ctypes.c_size_t(len(array)) for name, array in (
            ("real", self._input_values), ("integer", self._integer_values), ("output", self._output_values))}
        self._pick_reals = _picker(self._real_inputs)
        self._pick_integers = _picker(self._integer_inputs)
        # the Real and the Integer inputs the instance holds (None: not known)
        self._applied_reals: tuple | None = None
        self._applied_integers: tuple | None = None
        self._step_size = ctypes.c_double(0.0)  # the last step's size, as the call takes it
        self._initialized = False
        self.time = 0.0

    def _refs(self, names: Sequence[str]) -> list[int]:
        return [self.variables[name].valueReference for name in names]

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        from fmpy.fmi1 import calloc, free  # the allocators fmpy itself hands to FMUs

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
        except Exception:  # pragma: no cover - the proxy only formats printf arguments
            pass
        return callbacks

    def _error(self, what: str, error: Exception) -> PlantError:
        detail = self.messages[-1] if self.messages else str(error)
        return PlantError(f"{what} at t={self.time:.6f} s: {detail}")

    def start(self, parameters: Mapping[str, float] | None = None, start_time: float = 0.0,
              start_inputs: Mapping[str, float] | None = None,
              start_states: Mapping[str, float] | None = None) -> np.ndarray:
        """(Re)initialise the instance with parameter, input and state start values; returns the outputs."""
        parameters = dict(parameters or {})
        for name in parameters:
            variable = self.variables.get(name)
            if variable is None or variable.causality != "parameter":
                raise PlantError(f"{self.fmu_path.name}: {name!r} is not a tunable parameter")
        for name in start_states or {}:
            variable = self.variables.get(name)
            if variable is None or variable.initial != "exact" or variable.causality not in ("local", "output"):
                raise PlantError(f"{self.fmu_path.name}: {name!r} is not a state with a settable start value")
        self.messages.clear()
        self.time = start_time
        self._applied_reals = self._applied_integers = None
        try:
            # after any call since fmi2Instantiate (a start that failed half way too), back to
            # the instantiated state first
            if not self._fresh:
                self._fmu.reset()
            self._fresh = False
            self._fmu.setupExperiment(tolerance=self.tolerance, startTime=start_time)
            self._fmu.enterInitializationMode()
            values = {**parameters, **dict(start_inputs or {}), **dict(start_states or {})}
            integers = {name: int(round(v)) for name, v in values.items() if self.variables[name].type == "Integer"}
            reals = {name: v for name, v in values.items() if name not in integers}
            if reals:
                self._fmu.setReal(self._refs(list(reals)), list(reals.values()))
            if integers:
                self._fmu.setInteger(self._refs(list(integers)), list(integers.values()))
            self._fmu.exitInitializationMode()
        except FMICallException as error:
            raise self._error("initialisation failed", error) from error
        self._initialized = True
        self.time = start_time
        return self.read()

    def _failure(self, what: str, status: int) -> PlantError:
        """The error for an FMI call that returned `status`, worse than fmi2Warning (> 1)."""
        return self._error(what, FMICallException(function=what, status=status))

    def read(self) -> np.ndarray:
        """Current values of the outputs."""
        status = self._get_real(self._component, self._output_refs, self._counts["output"], self._output_values)
        if status > 1:
            raise self._failure("fmi2GetReal failed", status)
        return self._output_view.copy()

    def step(self, inputs: Sequence[float] | np.ndarray, step_size: float) -> np.ndarray:
        """Apply the inputs (in the order given at construction), advance one step, return the outputs."""
        self.set_inputs(inputs)
        if step_size != self._step_size.value:
            self._step_size = ctypes.c_double(step_size)
        status = self._do_step(self._component, ctypes.c_double(self.time), self._step_size, 1)
        if status > 1:
            raise self._failure("step failed", status)
        self.time += step_size
        return self.read()

    def set_inputs(self, inputs: Sequence[float] | np.ndarray) -> None:
        """Apply the inputs (in the order given at construction) without advancing time; the Real
        and the Integer ones each only when the instance does not hold them already."""
        reals = self._pick_reals(inputs)
        if reals != self._applied_reals:
            self._applied_reals = None  # until the call succeeded
            self._input_values[:] = reals
            status = self._set_real(self._component, self._input_refs, self._counts["real"], self._input_values)
            if status > 1:
                raise self._failure("fmi2SetReal failed", status)
            self._applied_reals = reals
        integers = self._pick_integers(inputs)
        if integers and integers != self._applied_integers:
            self._applied_integers = None
            self._integer_values[:] = [int(round(v)) for v in integers]
            status = self._set_integer(self._component, self._integer_refs, self._counts["integer"],
                                       self._integer_values)
            if status > 1:
                raise self._failure("fmi2SetInteger failed", status)
            self._applied_integers = integers

    def save_state(self) -> tuple[float, bytes]:
        """The instance's whole state (fmi2GetFMUstate, serialized) and the plant's time."""
        try:
            state = self._fmu.getFMUstate()
            try:
                return self.time, bytes(self._fmu.serializeFMUstate(state))
            finally:
                self._fmu.freeFMUstate(state)
        except FMICallException as error:
            raise self._error("saving the FMU state failed", error) from error

    def restore_state(self, saved: tuple[float, bytes]) -> None:
        """Back to a state from save_state: the instance holds that state's inputs again, so the
        next step sets its inputs whatever they are."""
        time, data = saved
        try:
            state = self._fmu.deSerializeFMUstate(data)
            try:
                self._fmu.setFMUstate(state)
            finally:
                self._fmu.freeFMUstate(state)
        except FMICallException as error:
            raise self._error("restoring the FMU state failed", error) from error
        self.time = time
        self._applied_reals = self._applied_integers = None

    def close(self) -> None:
        """Free the instance and remove the extracted FMU."""
        if self._fmu is not None:
            try:
                if self._initialized:
                    self._fmu.terminate()
            except FMICallException:
                pass
            self._fmu.freeInstance()
            self._fmu = None
            _MESSAGES.pop(self.instance_name, None)
            shutil.rmtree(self._unzip_dir, ignore_errors=True)

    def __enter__(self) -> FmuPlant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
