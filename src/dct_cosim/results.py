"""Writing a run's results: time series (CSV with units, NPZ), applied inputs, metrics, plots.

Every file is written to a temporary name in the target folder and renamed into place, so
a reader never sees half a file.
"""

from __future__ import annotations

import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from dct_cosim.master import INPUTS, OUTPUTS, RunResult

RAD_S_TO_RPM = 30 / math.pi


def write_atomic(path: Path, data: bytes) -> None:
    """Write bytes to `path` through a temporary file in the same folder and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.chmod(temporary, 0o644)  # mkstemp creates 0600; results are for everyone to read
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _csv(header: list[str], columns: np.ndarray) -> bytes:
    text = io.StringIO()
    text.write(",".join(header) + "\n")
    np.savetxt(text, columns, delimiter=",", fmt="%.17g")
    return text.getvalue().encode()


def write_results(result: RunResult, out_dir: Path | str, metrics: dict, plots: bool = True) -> list[Path]:
    """Write all result files of a run into out_dir; returns their paths."""
    out = Path(out_dir)
    written = []
    names = OUTPUTS + INPUTS
    table = np.column_stack([result.time, result.outputs, result.inputs])
    header = ["time [s]"] + [f"{name} [{result.units[name]}]" for name in names]
    path = out / "timeseries.csv"
    write_atomic(path, _csv(header, table))
    written.append(path)

    buffer = io.BytesIO()
    np.savez(buffer, time=result.time, **{name: table[:, 1 + i] for i, name in enumerate(names)},
             units=np.array([result.units[n] for n in names]), names=np.array(names))
    path = out / "timeseries.npz"
    write_atomic(path, buffer.getvalue())
    written.append(path)

    # the inputs as applied, in the FMI cross-check input layout: time, then FMU input names;
    # each row holds from its time to the next (zero-order hold at the communication step)
    path = out / "inputs.csv"
    write_atomic(path, _csv(["time"] + INPUTS, np.column_stack([result.time, result.inputs])))
    written.append(path)

    path = out / "metrics.json"
    write_atomic(path, (json.dumps(metrics, indent=2, allow_nan=False, default=_json_default) + "\n").encode())
    written.append(path)

    if plots and len(result.time) > 1:
        path = out / "overview.png"
        write_atomic(path, plot_overview(result))
        written.append(path)
    return written


def figure_png(figure, dpi: int = 100) -> bytes:
    """A matplotlib figure as PNG bytes (for write_atomic); the figure is closed."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    plt.close(figure)
    return buffer.getvalue()


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def plot_overview(result: RunResult) -> bytes:
    """The paper-style figure: clutch torques, engine and clutch speeds, output torque, vehicle speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.time
    figure, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    axes[0].plot(t, result.signal("clutch1_torque"), label="CL1 torque")
    axes[0].plot(t, result.signal("clutch2_torque"), label="CL2 torque")
    axes[0].plot(t, result.signal("clutch1_capacity"), "--", lw=0.8, label="CL1 capacity command")
    axes[0].plot(t, result.signal("clutch2_capacity"), "--", lw=0.8, label="CL2 capacity command")
    axes[0].set_ylabel("torque [N.m]")
    axes[1].plot(t, result.signal("engine_speed") * RAD_S_TO_RPM, label="engine")
    axes[1].plot(t, result.signal("solid_shaft_speed") * RAD_S_TO_RPM, label="CL1 (solid shaft)")
    axes[1].plot(t, result.signal("hollow_shaft_speed") * RAD_S_TO_RPM, label="CL2 (hollow shaft)")
    axes[1].set_ylabel("speed [rpm]")
    axes[2].plot(t, result.signal("output_shaft_torque"), label="output shaft torque To")
    axes[2].set_ylabel("torque [N.m]")
    axes[3].plot(t, result.signal("vehicle_speed") * 3.6, label="vehicle speed")
    axes[3].set_ylabel("speed [km/h]")
    axes[3].set_xlabel("time [s]")
    for shift in result.shifts:
        for axis in axes:
            axis.axvspan(shift["start_s"], shift["start_s"] + (shift["duration_s"] or 0.0), color="0.9", zorder=0)
    for axis in axes:
        axis.grid(True, lw=0.3)
        axis.legend(loc="best", fontsize=8)
    title = result.scenario.name + ("" if result.status == "ok" else f" (FAILED: {result.error})")
    axes[0].set_title(title, fontsize=10)
    figure.tight_layout()
    return figure_png(figure, dpi=110)
