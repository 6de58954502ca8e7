"""The site's figures, made from real runs when it builds: each figure is a list of dct-cosim
commands on the bundled scenarios, run as a user runs them (`python -m dct_cosim ...`), and the
images they write. A figure's folder is kept in the build folder under the digest of everything
that made it (the commands, dct-cosim's code, the Modelica library, the FMU's target and runtime,
the bundled scenarios), so a build with no change reruns nothing and a changed input reruns all.
No image is committed: what the site shows is what this code makes of these scenarios."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dct_cosim.resources import BUILD_DIR, MODELICA_DIR, RUNTIME_DIR, SCENARIO_DIR, TARGET_DIR

FORMAT = 1                     # of a figure's cached folder; a new format remakes them all
DONE_FILE = "figure.json"      # written last into a figure's folder: what made it and how long it took
OUT = "{out}"                  # the figure's folder in a command


@dataclass(frozen=True)
class PaperFigure:
    """A figure the paper reports, beside this run's: what, the paper's words or figure, and
    where the run's value is in a metrics.json (a dotted path; a number is formatted with `unit`)."""

    quantity: str
    paper: str
    metric: str
    unit: str = ""


@dataclass(frozen=True)
class Figure:
    """A figure of the site: the commands that make it (their arguments after `dct-cosim`, `{out}`
    standing for the figure's folder) and the images of that folder it shows."""

    name: str
    title: str
    caption: str
    commands: tuple[tuple[str, ...], ...]
    images: tuple[str, ...]
    metrics: str | None = None          # the metrics.json the paper's figures are read from
    paper: tuple[PaperFigure, ...] = ()


def _run(scenario: str, *extra: str) -> tuple[str, ...]:
    return ("run", scenario, "--out", f"{OUT}/{Path(scenario).name}", "--quiet", *extra)


FIGURES: tuple[Figure, ...] = (
    Figure("launch", "The paper's launch", "Launch in 1st at part throttle, CL1 closed by the PID of Eq. (35) on "
           "the engine-to-shaft slip (the paper's Figs. 6-8).", (_run("launch"),),
           ("launch/overview.png",), "launch/metrics.json",
           (PaperFigure("CL1 locked", "when the slip closes (Fig. 6)", "lock_time_s", "s"),
            PaperFigure("least engine speed", "above idle (Fig. 7)", "min_engine_speed_rpm", "rpm"))),
    Figure("creep", "The paper's creep", "Off the pedal, CL1 slips to hold the 5 km/h creep target by the PID on "
           "the speed error (the paper's Figs. 9-10).", (_run("creep"),), ("creep/overview.png",),
           "creep/metrics.json",
           (PaperFigure("creep speed", "target 5 km/h (Fig. 10)", "creep.mean_speed_kmh", "km/h"),
            PaperFigure("largest speed error", "close to the target (Fig. 10)", "creep.max_abs_speed_error_kmh",
                        "km/h"))),
    Figure("uphill_tow_launch", "The paper's uphill launch with a towing load",
           "+500 kg on an 8 % grade at 80 % throttle: the clutch takes a large torque for a long time (the "
           "paper's Fig. 11).", (_run("uphill_tow_launch"),), ("uphill_tow_launch/overview.png",),
           "uphill_tow_launch/metrics.json",
           (PaperFigure("CL1 locked", "a long time to engage fully (Fig. 11)", "lock_time_s", "s"),
            PaperFigure("CL1 energy", "large (Fig. 11)", "clutch1_energy_J", "J"))),
    Figure("upshift_1_2", "The paper's 1-2 power-on upshift",
           "Torque phase on feed-forward tables, inertia phase with CL2 on the PID of Eq. (36) (the paper's "
           "Figs. 12-14).", (_run("upshift_1_2"),), ("upshift_1_2/overview.png",), "upshift_1_2/metrics.json",
           (PaperFigure("shift starts", "about 8.2 s", "shifts.0.start_s", "s"),
            PaperFigure("inertia phase starts", "about 8.65 s", "shifts.0.phases.1.start_s", "s"),
            PaperFigure("shift done", "about 9.25 s", "shifts.0.end_s", "s"))),
    Figure("downshift_5_4", "The paper's 5-4 power-on downshift",
           "Inertia phase first: the off-going CL1 lets go until the engine flares slightly above the 4th gear's "
           "speed, then CL2 takes over on open-loop tables (the paper's Figs. 15-16).", (_run("downshift_5_4"),),
           ("downshift_5_4/overview.png",), "downshift_5_4/metrics.json",
           (PaperFigure("engine flare", "small (Fig. 16)", "shifts.0.engine_flare_rpm", "rpm"),
            PaperFigure("shift time", "not given", "shifts.0.duration_s", "s"))),
    Figure("driveability", "Driveability events of a 1-2 upshift",
           "The vehicle's filtered acceleration with the events found in the run (launch, the upshift) and their "
           "features marked ([driveability](driveability.md)).", (_run("upshift_1_2"),),
           ("upshift_1_2/driveability.png",)),
    Figure("cycle", "A drive cycle: the Elantra 7DCT on the HWFET",
           "Speed against the trace with its tolerance band, gear, engine speed, clutch temperatures and fuel.",
           (_run("cars/hwfet_elantra_7dct"),), ("hwfet_elantra_7dct/cycle.png",)),
    Figure("sweep", "A sweep of the 1-2 upshift's calibration",
           "The torque-phase ramp and the inertia phase's design time on a 4 x 4 grid: each metric against each "
           "value, and the trade-off between shift time, jerk and clutch energy.",
           (("sweep", "scenarios/sweeps/upshift_ramps.toml", "--workers", "2", "--out", f"{OUT}/sweep"),),
           ("sweep/sweep_metrics.png", "sweep/sweep_front.png")),
    Figure("comparison", "A run against a log",
           "The 1-2 upshift through the FMU against the same scenario on the paper-equation reference plant, "
           "written as a CSV log the way a measured log is read (no measured log is bundled).",
           (_run("upshift_1_2", "--no-plots"),
            ("run", "upshift_1_2", "--plant", "reference", "--format", "csv", "--no-plots", "--quiet",
             "--out", f"{OUT}/reference"),
            ("compare", f"{OUT}/upshift_1_2", f"{OUT}/reference/timeseries.csv", "--out", f"{OUT}/comparison")),
           ("comparison/comparison.png",)),
)


class FigureError(RuntimeError):
    """A figure's command failed; the message names the figure, the command and its output."""


def _tree_digest(digest: Any, folder: Path, skip: tuple[str, ...] = ()) -> None:
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                       and not set(skip) & set(p.relative_to(folder).parts)):
        digest.update(path.relative_to(folder).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")


def inputs_digest() -> str:
    """SHA-256 of what every figure is made from except its commands: dct-cosim's Python code,
    the Modelica library, the FMU's target and runtime, the bundled scenarios. The site's own code
    (`docsite/`) is left out: it shows the figures and makes none of them."""
    import dct_cosim

    digest = hashlib.sha256(f"format {FORMAT}\0".encode())
    for folder in (Path(dct_cosim.__file__).resolve().parent, MODELICA_DIR, TARGET_DIR, RUNTIME_DIR, SCENARIO_DIR):
        digest.update(folder.name.encode() + b"\0")
        _tree_digest(digest, folder, skip=("docsite",) if folder.name == "dct_cosim" else ())
    return digest.hexdigest()


def figure_digest(figure: Figure, inputs: str) -> str:
    return hashlib.sha256(json.dumps([inputs, figure.commands, figure.images]).encode()).hexdigest()[:20]


def cache_root() -> Path:
    return BUILD_DIR / "site-figures"


def _command_line(arguments: tuple[str, ...], out: str) -> list[str]:
    return [argument.replace(OUT, out) for argument in arguments]


def shown_command(arguments: tuple[str, ...]) -> str:
    """A command as the gallery shows it (the figure's folder as `out`)."""
    return "dct-cosim " + " ".join(_command_line(arguments, "out"))


def make_figure(figure: Figure, inputs: str, root: Path | None = None) -> tuple[Path, bool]:
    """The figure's folder, made if the cache has none for these inputs; and whether it was made.
    Made in a work folder and renamed into place whole; the older folders of the figure removed."""
    root = root or cache_root()
    folder = root / f"{figure.name}-{figure_digest(figure, inputs)}"
    if (folder / DONE_FILE).is_file():
        return folder, False
    root.mkdir(parents=True, exist_ok=True)
    work = root / f".work-{figure.name}-{os.getpid()}"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    start = time.perf_counter()
    for arguments in figure.commands:
        command = [sys.executable, "-m", "dct_cosim", *_command_line(arguments, str(work))]
        done = subprocess.run(command, cwd=SCENARIO_DIR.parent, capture_output=True, text=True)
        if done.returncode != 0:
            shutil.rmtree(work, ignore_errors=True)
            raise FigureError(f"figure {figure.name!r}: {shown_command(arguments)} exited with {done.returncode}:"
                              f"\n{(done.stdout + done.stderr)[-3000:]}")
    missing = [image for image in figure.images if not (work / image).is_file()]
    if missing:
        shutil.rmtree(work, ignore_errors=True)
        raise FigureError(f"figure {figure.name!r}: its commands wrote no {', '.join(missing)}")
    (work / DONE_FILE).write_text(json.dumps({"format": FORMAT, "inputs": inputs, "commands": figure.commands,
                                              "wall_s": round(time.perf_counter() - start, 2)}, indent=1))
    for older in root.glob(f"{figure.name}-*"):
        shutil.rmtree(older, ignore_errors=True)
    work.rename(folder)
    return folder, True


def _metric(metrics: dict, path: str) -> Any:
    value: Any = metrics
    for part in path.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def _value(value: Any, unit: str) -> str:
    if isinstance(value, float):
        text = f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}" if abs(value) < 1 else f"{value:.3f}"
        return f"{text} {unit}".strip()
    return f"{value} {unit}".strip()


def figure_markdown(figure: Figure, folder: Path, images_uri: str) -> str:
    """The figure as a page shows it: its images, caption, the paper's figures beside the run's
    and the commands that made it. `images_uri` is where the page finds the figure's images."""
    lines = [f"**{figure.title}.** {figure.caption}", ""]
    lines += [f"![{figure.title}: {Path(image).name}]({images_uri}/{image})" for image in figure.images]
    lines.append("")
    if figure.paper and figure.metrics:
        metrics = json.loads((folder / figure.metrics).read_text())
        lines += ["| | the paper | this run |", "| --- | --- | --- |"]
        lines += [f"| {p.quantity} | {p.paper} | {_value(_metric(metrics, p.metric), p.unit)} |" for p in figure.paper]
        lines.append("")
    lines += ["Made by:", "", "```sh", *(shown_command(arguments) for arguments in figure.commands), "```", ""]
    return "\n".join(lines)


def copy_images(figure: Figure, folder: Path, target: Path) -> None:
    """The figure's images into the site's docs folder (replaced whole, so none goes stale)."""
    shutil.rmtree(target, ignore_errors=True)
    for image in figure.images:
        (target / image).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(folder / image, target / image)


def figure_named(name: str) -> Figure:
    for figure in FIGURES:
        if figure.name == name:
            return figure
    raise KeyError(f"no figure {name!r} (the figures: {', '.join(f.name for f in FIGURES)})")
