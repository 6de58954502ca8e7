"""The C stepper (`stepper.c`): an FMI 2.0 instance's inputs, fmi2DoStep and outputs in one call.

Compiled on first use with the C compiler that builds the FMUs, into the build folder under a
name that digests its source and flags, so an edited source is compiled again and concurrent
processes (a sweep's workers) share one library.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from dct_cosim.plants.build import CFLAGS, BuildError, c_compiler, writable_folder
from dct_cosim.resources import BUILD_DIR

SOURCE = Path(__file__).with_name("stepper.c")

# Stepper.failed_call: the call a failure came from
FAILED_CALLS = {1: "fmi2SetReal", 2: "fmi2SetInteger", 3: "fmi2DoStep", 4: "fmi2GetReal", 5: "an Integer input",
                6: "an output"}
INTEGER_INPUT, OUTPUT_NOT_FINITE = 5, 6

_int_p = ctypes.POINTER(ctypes.c_int)
_uint_p = ctypes.POINTER(ctypes.c_uint)
_double_p = ctypes.POINTER(ctypes.c_double)


class Stepper(ctypes.Structure):
    """The C struct of `stepper.c`, field for field."""

    _fields_ = [
        ("component", ctypes.c_void_p),
        ("set_real", ctypes.c_void_p),
        ("set_integer", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("get_real", ctypes.c_void_p),
        ("n_reals", ctypes.c_int),
        ("n_integers", ctypes.c_int),
        ("n_outputs", ctypes.c_int),
        ("real_slots", _int_p),
        ("integer_slots", _int_p),
        ("real_refs", _uint_p),
        ("integer_refs", _uint_p),
        ("output_refs", _uint_p),
        ("inputs", _double_p),
        ("reals", _double_p),
        ("integers", _int_p),
        ("outputs", _double_p),
        ("holds_reals", ctypes.c_int),
        ("holds_integers", ctypes.c_int),
        ("failed_call", ctypes.c_int),
        ("failed_slot", ctypes.c_int),
        ("time", ctypes.c_double),
    ]


FIELD_TYPES: dict[str, Any] = {field[0]: field[1] for field in Stepper._fields_}


def library_path(out_dir: Path = BUILD_DIR / "stepper") -> Path:
    """The compiled stepper, compiled now unless a library of this source and these flags exists."""
    digest = hashlib.sha256(SOURCE.read_bytes() + " ".join(CFLAGS).encode()).hexdigest()[:16]
    library = out_dir / f"stepper-{digest}.so"
    if library.is_file():
        return library
    cc = c_compiler()
    writable_folder(out_dir)
    handle, partial = tempfile.mkstemp(prefix="stepper-", suffix=".so", dir=out_dir)
    os.close(handle)
    try:
        compiled = subprocess.run([cc, *CFLAGS, str(SOURCE), "-o", partial, "-lm"], capture_output=True, text=True,
                                  check=False)
        if compiled.returncode != 0:
            raise BuildError(f"C compilation of {SOURCE.name} failed:\n{compiled.stderr}")
        os.replace(partial, library)  # whole or not at all, whoever compiled it first
    finally:
        if os.path.exists(partial):
            os.unlink(partial)
    return library


_LIBRARY: ctypes.CDLL | None = None


def _unconverted(function: Any) -> Any:
    """A C function of the stepper called without ctypes converting its arguments (they are
    ctypes objects already); returns the status as an int."""
    address = ctypes.cast(function, ctypes.c_void_p).value
    if address is None:  # pragma: no cover - a library without the symbol fails at its lookup first
        raise OSError("stepper: a function at address 0")
    unchecked = ctypes.CFUNCTYPE(ctypes.c_int)(address)
    unchecked.argtypes = None  # type: ignore[assignment]  # (typeshed: a sequence; ctypes takes None: no conversion)
    return unchecked


def _library() -> ctypes.CDLL:
    global _LIBRARY
    if _LIBRARY is None:
        _LIBRARY = ctypes.CDLL(str(library_path()))
    return _LIBRARY


def functions() -> tuple[Any, Any, Any]:
    """stepper_set_inputs(stepper), stepper_get_outputs(stepper), stepper_step(stepper, step_size)."""
    return tuple(_unconverted(getattr(_library(), name))
                 for name in ("stepper_set_inputs", "stepper_get_outputs", "stepper_step"))


def replay_function() -> Any:
    """stepper_replay(stepper, rows, row_length, count, step_size, out, count_done): the plant
    alone over recorded inputs, from C (its arguments converted by ctypes: one call per replay)."""
    replay = _library().stepper_replay
    replay.argtypes = [ctypes.POINTER(Stepper), _double_p, ctypes.c_int, ctypes.c_int, ctypes.c_double, _double_p,
                       _int_p]
    replay.restype = ctypes.c_int
    return replay
