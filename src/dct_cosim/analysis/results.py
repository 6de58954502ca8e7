"""Writing a run's results: time series (CSV with units, NPZ), applied inputs, metrics, plots.

Every file is written to a temporary name in the target folder and renamed into place, so
a reader never sees half a file.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import multiprocessing
import signal
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dct_cosim.contract import INPUTS, INTEGER_INPUTS, OUTPUTS
from dct_cosim.cosim.result import RunResult
from dct_cosim.figures import MARGINS, figure_png, plot_driveability, pyplot
from dct_cosim.files import finite_json, write_atomic
from dct_cosim.folders import FolderKind, atomic_folder, check_owned_folder

RAD_S_TO_RPM = 30 / math.pi


WRITE_ROWS = 16_384  # samples formatted and written at a time: a long run is written block by block


def _blocks(result: RunResult, with_outputs: bool = True):
    """The run's samples as (time, outputs, inputs) blocks of WRITE_ROWS rows (outputs empty when
    not wanted): memory holds one block, whatever the run's length."""
    for start in range(0, len(result.times), WRITE_ROWS):
        stop = start + WRITE_ROWS
        outputs = result.output_samples.block(start, stop) if with_outputs else np.empty((0, 0))
        yield result.times.part(start, stop), outputs, result.input_samples.block(start, stop)


def _write_csv(path: Path, header: list[str], tables) -> Path:
    """A CSV written block by block (inside a work folder: the folder's replacement makes it whole)."""
    with open(path, "wb") as stream:
        stream.write((",".join(header) + "\n").encode())
        for table in tables:
            text = io.StringIO()
            np.savetxt(text, table, delimiter=",", fmt="%.17g")
            stream.write(text.getvalue().encode())
    return path


def _write_npz(path: Path, result: RunResult, names: Sequence[str]) -> Path:
    """timeseries.npz as numpy's savez writes it (one .npy member per signal, time, units, names),
    the samples WRITE_ROWS at a time: memory holds one part, whatever the run's length."""
    import zipfile

    def member(archive: zipfile.ZipFile, name: str, array: np.ndarray) -> None:
        with archive.open(f"{name}.npy", "w", force_zip64=True) as stream:
            np.lib.format.write_array(stream, np.asanyarray(array), allow_pickle=False)

    def samples(archive: zipfile.ZipFile, name: str, part) -> None:
        # the header numpy's write_array gives a 1-D float64 array, then the data part by part
        count = len(result.times)
        with archive.open(f"{name}.npy", "w", force_zip64=True) as stream:
            np.lib.format.write_array_header_1_0(stream, {"descr": "<f8", "fortran_order": False, "shape": (count,)})
            for start in range(0, count, WRITE_ROWS):
                stream.write(np.ascontiguousarray(part(start, start + WRITE_ROWS), dtype="<f8").tobytes())

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as archive:
        samples(archive, "time", result.times.part)
        for name in names:
            samples(archive, name, lambda start, stop, name=name: result.signal_part(name, start, stop))
        member(archive, "units", np.array([result.units[n] for n in names]))
        member(archive, "names", np.array(names))
    return path


RESULT_FILES = {"timeseries.csv", "timeseries.npz", "timeseries.mf4", "inputs.csv", "start_values.json",
                "metrics.json", "overview.png", "cycle.png", "driveability.png"}


def replay_start_values(result: RunResult) -> dict[str, float | int]:
    """What an importer sets before initialisation to replay a run from its recorded inputs: its
    parameters, its first step's inputs (gear selections as integers) and the states of its
    settled start."""
    first = {name: (int(value) if name in INTEGER_INPUTS else float(value))
             for name, value in zip(INPUTS, result.input_samples.block(0, 1)[0], strict=True)}
    return {**result.scenario.parameters, **first, **result.start_values}


def replay_document(result: RunResult) -> dict:
    """`start_values.json`: with `inputs.csv`, all an FMI importer needs to replay the run."""
    return {
        "about": "Start values to set on the plant FMU before its initialisation (fmi2SetReal, or "
                 "fmi2SetInteger for the Integer ones), then the rows of inputs.csv applied one per "
                 "communication step of step_s from start_time_s (each row holds until the next).",
        "model": "DCT.Driveline",
        "step_s": result.scenario.step_s,
        "start_time_s": 0.0,
        "stop_time_s": result.times.last,
        "integer_variables": sorted(name for name in INTEGER_INPUTS),
        "start_values": replay_start_values(result),
    }


def is_result_folder(folder: Path) -> bool:
    """Is `folder` a run's result folder? Its marker is its metrics.json, naming its scenario and
    status; file names alone are not (a folder of one's own inputs.csv is no result)."""
    try:
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(metrics, dict) and "scenario" in metrics and "status" in metrics


def check_output_folder(out_dir: Path | str) -> Path:
    """Fail before any work when a result folder cannot be written there: a file, a folder that
    is not empty and not a run's results (a result folder replaces what was there), or no
    permission. A symlink is followed: the result goes where it points. A mount point is written
    in place (see `atomic_folder`)."""
    return check_owned_folder(out_dir, "a run's results", RESULT_FILES, is_result_folder, "--out ")


def check_files_folder(out_dir: Path | str, inputs: tuple[Path | str, ...] = ()) -> Path:
    """Fail before any work when a command that adds its own files to a folder (sweep, calibrate,
    compare) cannot: `--out` is a file, a run's result folder (which holds that run alone: a later
    run there would replace it whole, the added files with it), or one of the command's inputs.
    A symlink is followed: the files go where it points."""
    given = Path(out_dir)
    out = given.resolve()
    if out.exists() and not out.is_dir():
        raise OSError(f"--out {given}: exists and is not a folder")
    for source in inputs:
        if out == Path(source).resolve():
            raise OSError(f"--out {given}: is an input of this command ({source}); give another folder")
    if out.is_dir() and is_result_folder(out):
        raise OSError(f"--out {given}: is a run's result folder, which holds that run alone; give another folder")
    return out


RESULT_FOLDER = FolderKind(check_output_folder, frozenset(RESULT_FILES), "metrics.json")


FORMATS = ("csv", "npz", "mf4")


def write_results(result: RunResult, out_dir: Path | str, metrics: dict, plots: bool = True,
                  formats: tuple[str, ...] = ("csv", "npz"), plotter: Plotter | None = None) -> list[Path]:
    """Write all result files of a run as one folder (see atomic_folder); returns their paths.
    `formats` picks the time series files: CSV, NPZ and ASAM MDF4 (timeseries.mf4); the plots
    are drawn by `plotter` when one is given, while the other files are written."""
    out = Path(out_dir)
    with atomic_folder(out, RESULT_FOLDER) as work:
        names = _write_files(result, work, metrics, plots, formats, plotter)
    return [out / name for name in names]


def _write_files(result: RunResult, out: Path, metrics: dict, plots: bool, formats: tuple[str, ...],
                 plotter: Plotter | None) -> list[str]:
    written = []
    if plots and plotter is not None:
        plotter.submit(result, metrics.get("driveability"))
    names = OUTPUTS + INPUTS
    header = ["time [s]"] + [f"{name} [{result.units[name]}]" for name in names]
    if "csv" in formats:
        written.append(_write_csv(out / "timeseries.csv", header,
                                  (np.column_stack(block) for block in _blocks(result))))
    if "npz" in formats:
        written.append(_write_npz(out / "timeseries.npz", result, names))
    if "mf4" in formats:
        from dct_cosim.analysis.mdf import write_mdf

        written.append(write_mdf(result, out / "timeseries.mf4"))

    # the inputs as applied, in the FMI cross-check input layout: time, then FMU input names;
    # each row holds from its time to the next (zero-order hold at the communication step). A run
    # that kept only every n-th step (a drive cycle) has no replayable inputs, so none are written.
    if result.sample_s <= result.scenario.step_s * (1 + 1e-9):
        written.append(_write_csv(out / "inputs.csv", ["time", *INPUTS],
                                  (np.column_stack([time, inputs]) for time, _, inputs in _blocks(result, False))))
        if np.all(np.isfinite(result.input_samples.block(0, 1)[0])):  # (a run that failed at its start applied none)
            path = out / "start_values.json"
            write_atomic(path, (json.dumps(replay_document(result), indent=2, allow_nan=False) + "\n").encode())
            written.append(path)

    path = out / "metrics.json"
    write_atomic(path, (json.dumps(finite_json(metrics), indent=2, allow_nan=False, default=_json_default)
                        + "\n").encode())
    written.append(path)

    if plots:
        for name, png in (plotter.collect(result, metrics.get("driveability")) if plotter is not None
                          else plot_all(result, metrics.get("driveability"))).items():
            path = out / name
            write_atomic(path, png)
            written.append(path)
    return [path.name for path in written]


def plot_all(result: RunResult, driveability: dict | None = None) -> dict[str, bytes]:
    """A run's plots as PNG bytes by file name: the overview, for a drive cycle its own, and its
    driveability events where the run has some (`driveability`: its report in metrics.json)."""
    if len(result.times) < 2:
        return {}
    pngs = {"overview.png": plot_overview(result)}
    if result.scenario.cycle is not None:
        pngs["cycle.png"] = plot_cycle(result)
    if driveability and driveability.get("events"):
        from dct_cosim.analysis.driveability import filtered_acceleration

        pngs["driveability.png"] = plot_driveability(result.time, filtered_acceleration(result), driveability,
                                                     result.scenario.name)
    return pngs


def _serve_plots(connection) -> None:
    """The plot process: import matplotlib at once, then draw the one run it is sent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and ends this process
    pyplot()
    try:
        sent = connection.recv()
    except EOFError:
        return
    if sent is not None:
        try:
            connection.send(("ok", plot_all(*sent)))
        except Exception as error:  # reported to the parent, which draws the plots itself
            connection.send(("error", f"{type(error).__name__}: {error}"))


class Plotter:
    """Draws a run's plots in a helper process. Started before the run, it imports matplotlib on
    the other core while the run computes, and draws while the other result files are written:
    plots then add little to a run's wall time instead of half of it."""

    def __init__(self) -> None:
        methods = multiprocessing.get_all_start_methods()
        context: Any = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_serve_plots, args=(child,), name="dct-cosim-plots", daemon=True)
        self._process.start()
        child.close()
        self._submitted = False

    def submit(self, result: RunResult, driveability: dict | None = None) -> None:
        """Send the run (and its driveability report) to be drawn (once)."""
        try:
            self._connection.send((result, driveability))
            self._submitted = True
        except (BrokenPipeError, OSError):
            self._submitted = False

    def collect(self, result: RunResult, driveability: dict | None = None) -> dict[str, bytes]:
        """The plots of the submitted run; drawn here if the helper could not."""
        if self._submitted:
            try:
                status, value = self._connection.recv()
                if status == "ok":
                    return value
            except (EOFError, OSError):
                pass
        return plot_all(result, driveability)

    def close(self) -> None:
        with contextlib.suppress(BrokenPipeError, OSError):
            if not self._submitted:
                self._connection.send(None)
        self._connection.close()
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.terminate()

    def __enter__(self) -> Plotter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


PLOT_POINTS = 200_000  # samples a plot line draws at most: of a longer run, every n-th


def _stride(result: RunResult) -> int:
    return max(1, -(-len(result.times) // PLOT_POINTS))


def _thinned(result: RunResult):
    """The times and a signal reader a plot draws from: every sample of a run up to PLOT_POINTS,
    every n-th of a longer one (a plot is some 1000 pixels wide; an hour at 1 ms is 3.6 million)."""
    stride = _stride(result)
    rows = stride * (WRITE_ROWS // 4)  # read part by part, each part starting on a drawn sample

    def thinned(part) -> np.ndarray:
        return np.concatenate([part(start, start + rows)[::stride] for start in range(0, len(result.times), rows)])

    return thinned(result.times.part), lambda name: thinned(lambda a, b: result.signal_part(name, a, b))


def plot_overview(result: RunResult) -> bytes:
    """The paper-style figure: clutch torques, engine and clutch speeds, output torque, vehicle speed."""
    plt = pyplot()
    t, trace = _thinned(result)
    figure, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    axes[0].plot(t, trace("clutch1_torque"), label="CL1 torque")
    axes[0].plot(t, trace("clutch2_torque"), label="CL2 torque")
    axes[0].plot(t, trace("clutch1_capacity"), "--", lw=0.8, label="CL1 capacity command")
    axes[0].plot(t, trace("clutch2_capacity"), "--", lw=0.8, label="CL2 capacity command")
    axes[0].set_ylabel("torque [N.m]")
    axes[1].plot(t, trace("engine_speed") * RAD_S_TO_RPM, label="engine")
    axes[1].plot(t, trace("solid_shaft_speed") * RAD_S_TO_RPM, label="CL1 (solid shaft)")
    axes[1].plot(t, trace("hollow_shaft_speed") * RAD_S_TO_RPM, label="CL2 (hollow shaft)")
    axes[1].set_ylabel("speed [rpm]")
    axes[2].plot(t, trace("output_shaft_torque"), label="output shaft torque To")
    axes[2].set_ylabel("torque [N.m]")
    axes[3].plot(t, trace("vehicle_speed") * 3.6, label="vehicle speed")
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
    figure.subplots_adjust(**MARGINS)
    return figure_png(figure, dpi=110)


def plot_cycle(result: RunResult) -> bytes:
    """A drive cycle: speed against the trace with the tolerance band, the gear, engine speed,
    clutch temperatures and cumulative fuel."""
    from dct_cosim.analysis.filters import engaged_gear
    from dct_cosim.inputs.cycles import BAND_KMH, FUEL_DENSITY

    plt = pyplot()
    (t, trace), cycle = _thinned(result), result.scenario.cycle
    if cycle is None:
        raise ValueError(f"{result.scenario.name}: no drive cycle to plot")
    figure, axes = plt.subplots(5, 1, figsize=(11, 12), sharex=True)
    wanted = cycle.speed * 3.6
    axes[0].fill_between(cycle.time, wanted - BAND_KMH, wanted + BAND_KMH, color="0.85", lw=0, label="tolerance band")
    axes[0].plot(cycle.time, wanted, "k", lw=0.6, label=f"{cycle.name} trace")
    axes[0].plot(t, trace("vehicle_speed") * 3.6, lw=0.8, label="vehicle speed")
    axes[0].set_ylabel("speed [km/h]")
    axes[1].step(t, engaged_gear(trace), where="post", lw=0.8)
    axes[1].set_ylabel("gear")
    axes[2].plot(t, trace("engine_speed") * RAD_S_TO_RPM, lw=0.6)
    axes[2].set_ylabel("engine [rpm]")
    axes[3].plot(t, trace("clutch1_temperature") - 273.15, lw=0.8, label="CL1")
    axes[3].plot(t, trace("clutch2_temperature") - 273.15, lw=0.8, label="CL2")
    axes[3].set_ylabel("clutch [degC]")
    axes[4].plot(t, trace("fuel_mass") / FUEL_DENSITY, lw=0.8)
    axes[4].set_ylabel("fuel [l]")
    axes[4].set_xlabel("time [s]")
    for axis in axes:
        axis.grid(True, lw=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[3].legend(loc="upper left", fontsize=8)
    title = result.scenario.name + ("" if result.status == "ok" else f" (FAILED: {result.error})")
    axes[0].set_title(title, fontsize=10)
    figure.subplots_adjust(**{**MARGINS, "left": 0.07})
    return figure_png(figure, dpi=100)
