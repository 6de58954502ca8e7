"""The driveline FMU as a plant: one fmpy FMU2Slave instance, value references resolved once.

Each communication step sets the Real inputs in one fmi2SetReal call and the gears in one
fmi2SetInteger, each only when the instance does not hold those values already, steps, and reads
all outputs in one fmi2GetReal call: the four calls made from C in one call from Python
(`stepper`), through buffers allocated once. The instance is reused across runs through fmi2Reset.
"""

from __future__ import annotations

import ctypes
import itertools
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

from dct_cosim.plants import stepper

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
        real_slots = [i for i, name in enumerate(self.inputs) if self.variables[name].type == "Real"]
        integer_slots = [i for i, name in enumerate(self.inputs) if self.variables[name].type == "Integer"]
        if len(real_slots) + len(integer_slots) != len(self.inputs):
            raise PlantError(f"{self.fmu_path.name}: inputs must be Real or Integer variables")
        self._unzip_dir = extract(str(self.fmu_path))
        self._callbacks = self._make_callbacks()
        self._fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=self._unzip_dir,
                              modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                              instanceName=self.instance_name)
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)
        self._fresh = True  # nothing called since fmi2Instantiate: no reset needed
        # the per-step calls go through the C stepper (fmpy's Python wrappers, and even four
        # ctypes calls, cost more than the FMU's own work at a 1 ms step); its buffers live here
        self._buffers = {
            "real_slots": (ctypes.c_int * len(real_slots))(*real_slots),
            "integer_slots": (ctypes.c_int * len(integer_slots))(*integer_slots),
            "real_refs": (fmi2ValueReference * len(real_slots))(*self._refs([self.inputs[i] for i in real_slots])),
            "integer_refs": (fmi2ValueReference * len(integer_slots))(
                *self._refs([self.inputs[i] for i in integer_slots])),
            "output_refs": (fmi2ValueReference * len(self.outputs))(*self._refs(self.outputs)),
            "inputs": (fmi2Real * len(self.inputs))(),
            "reals": (fmi2Real * len(real_slots))(),
            "integers": (fmi2Integer * len(integer_slots))(),
            "outputs": (fmi2Real * len(self.outputs))(),
        }
        functions = self._fmu._functions
        self._stepper = stepper.Stepper(
            component=self._fmu.component, n_reals=len(real_slots), n_integers=len(integer_slots),
            n_outputs=len(self.outputs),
            **{name: ctypes.cast(functions[f"fmi2{call}"], ctypes.c_void_p).value for name, call in (
                ("set_real", "SetReal"), ("set_integer", "SetInteger"), ("do_step", "DoStep"),
                ("get_real", "GetReal"))},
            **{name: ctypes.cast(array, stepper.FIELD_TYPES[name]) for name, array in self._buffers.items()})
        self._stepper_ref = ctypes.byref(self._stepper)
        self._set_inputs, self._get_outputs, self._step = stepper.functions()
        self._inputs = self._buffers["inputs"]
        self._output_view = np.frombuffer(self._buffers["outputs"], dtype=np.float64)  # read() returns copies
        self._step_size = ctypes.c_double(0.0)  # the last step's size, as the call takes it
        self._initialized = False

    @property
    def time(self) -> float:
        """The instance's time: the start time, advanced by each step."""
        return self._stepper.time

    @time.setter
    def time(self, value: float) -> None:
        self._stepper.time = value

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
        self._forget_inputs()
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

    def _failure(self, status: int) -> PlantError:
        """The error for a stepper call that returned `status`, worse than fmi2Warning (> 1)."""
        call = self._stepper.failed_call
        if call == stepper.INTEGER_INPUT:
            slot = self._stepper.failed_slot
            return PlantError(f"{self.fmu_path.name}: Integer input {self.inputs[slot]!r} = {self._inputs[slot]!r} "
                              f"at t={self.time:.6f} s is no integer")
        if call == stepper.OUTPUT_NOT_FINITE:
            slot = self._stepper.failed_slot
            return PlantError(f"{self.fmu_path.name}: non-finite plant outputs at t={self.time:.6f} s "
                              f"({self.outputs[slot]} = {float(self._output_view[slot])!r})")
        what = {"fmi2DoStep": "step failed"}.get(stepper.FAILED_CALLS[call], f"{stepper.FAILED_CALLS[call]} failed")
        return self._error(what, FMICallException(function=stepper.FAILED_CALLS[call], status=status))

    def _forget_inputs(self) -> None:
        """The instance's inputs are not known (a start, a restored state): the next step sets them all."""
        self._stepper.holds_reals = self._stepper.holds_integers = 0

    def _fill_inputs(self, inputs: Sequence[float] | np.ndarray) -> None:
        """The inputs into the stepper's buffer (in the order given at construction)."""
        try:
            self._inputs[:] = inputs
        except (TypeError, ValueError) as error:
            raise PlantError(f"{self.fmu_path.name}: expected {len(self.inputs)} numbers for the inputs "
                             f"{', '.join(self.inputs)}, got {inputs!r}") from error

    def read(self) -> np.ndarray:
        """Current values of the outputs."""
        status = self._get_outputs(self._stepper_ref)
        if status > 1:
            raise self._failure(status)
        return self._output_view.copy()

    def step(self, inputs: Sequence[float] | np.ndarray, step_size: float) -> np.ndarray:
        """Apply the inputs (in the order given at construction), advance one step, return the outputs
        (PlantError if the FMU fails or an output is not finite)."""
        try:
            self._inputs[:] = inputs
        except (TypeError, ValueError):
            self._fill_inputs(inputs)  # says what was expected
        if step_size != self._step_size.value:
            self._step_size = ctypes.c_double(step_size)
        status = self._step(self._stepper_ref, self._step_size)
        if status > 1:
            raise self._failure(status)
        return self._output_view.copy()

    def replay(self, inputs: np.ndarray, step_size: float) -> np.ndarray:
        """Step through recorded inputs (a row per step, in the order given at construction) in one
        call into C, nothing else running between the steps; returns the outputs after each step (a
        row per step). The same steps as `step` row by row, bit for bit: its time is the floor
        under any co-simulation of this FMU on these inputs (the benchmark's FMU-alone time)."""
        rows = np.ascontiguousarray(inputs, dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] != len(self.inputs):
            raise PlantError(f"{self.fmu_path.name}: replay inputs of shape {rows.shape}, expected (steps, "
                             f"{len(self.inputs)}) in the order {', '.join(self.inputs)}")
        out = np.empty((len(rows), len(self.outputs)))
        done = ctypes.c_int(0)
        double_p = ctypes.POINTER(ctypes.c_double)
        status = stepper.replay_function()(self._stepper_ref, rows.ctypes.data_as(double_p), rows.shape[1], len(rows),
                                           step_size, out.ctypes.data_as(double_p), ctypes.byref(done))
        if status > 1:
            self._inputs[:] = rows[done.value]  # the row that failed, for the message
            raise self._failure(status)
        return out

    def set_inputs(self, inputs: Sequence[float] | np.ndarray) -> None:
        """Apply the inputs (in the order given at construction) without advancing time; the Real
        and the Integer ones each only when the instance does not hold them already."""
        self._fill_inputs(inputs)
        status = self._set_inputs(self._stepper_ref)
        if status > 1:
            raise self._failure(status)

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
        self._forget_inputs()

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
