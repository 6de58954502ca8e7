"""Command line interface: a thin layer over the package's functions (the arguments here, what each
command does in cli_commands.py)."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from dct_cosim.cli_commands import (
    CSV_ROWS,
    baseline_command,
    build_command,
    calibrate_command,
    check_command,
    compare_command,
    design_schedule_command,
    drives_command,
    export_command,
    export_reference_command,
    init_command,
    run_command,
    scenarios_command,
    ssp_command,
    sweep_command,
)
from dct_cosim.cosim.master import Interrupted, raise_interrupted
from dct_cosim.inputs.scenario import DEFAULT_SCENARIO, ScenarioError
from dct_cosim.plants.build import DEFAULT_MODEL, BuildError
from dct_cosim.plants.plant import PlantError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dct-cosim", description="Dual clutch transmission co-simulation")
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="compile the Modelica model into an FMI 2.0 FMU "
                                "(Co-Simulation and Model Exchange)")
    build.add_argument("model", nargs="?", default=DEFAULT_MODEL, help="Modelica class (default: %(default)s)")
    build.add_argument("--force", action="store_true", help="rebuild even when nothing changed")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                       help="FMI version (default: %(default)s; FMI 3.0 goes to fmu/build/fmi3)")
    build.add_argument("--platforms",
                       help="binaries folders, comma-separated: for FMI 2 from linux64, win64, darwin64 (universal); "
                            "for FMI 3 from x86_64-linux, x86_64-windows, x86_64-darwin, aarch64-darwin, aarch64-linux "
                            "(all but x86_64 Linux with zig cc from the ziglang package; default: x86_64 Linux only)")
    build.set_defaults(handler=build_command)
    ssp = commands.add_parser("ssp", help="package the Driveline FMU as an SSP system with a parameter set per vehicle")
    ssp.add_argument("--vehicle", action="append", type=Path,
                     help="vehicle TOML file (repeat; default: every file in scenarios/vehicles; the first is bound)")
    ssp.add_argument("--out", help="the .ssp to write (default: next to the FMU)")
    ssp.add_argument("--platforms", help="FMI 2 binaries folders of the FMU (as for build)")
    ssp.add_argument("--closed-loop", metavar="SCENARIO", type=Path,
                     help="package the whole car instead: the plant, the scenario's controller and driver as FMUs, "
                          "connected, the plant at the scenario's vehicle and settled start")
    ssp.set_defaults(handler=ssp_command)
    export = commands.add_parser("export-controller", help="export a scenario's controller and driver as FMI 2.0 "
                                 "Co-Simulation FMUs (Controller.fmu, Driver.fmu; they need this Python to run)")
    export.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO), help="scenario TOML file")
    export.add_argument("--out", help="folder for the two FMUs (default: fmu/build/<scenario name>)")
    export.set_defaults(handler=export_command)
    reference = commands.add_parser("export-reference-plant", help="export the paper-equation reference plant as an "
                                    "FMI 2.0 Co-Simulation FMU with the Driveline's contract (run it with --plant)")
    reference.add_argument("--out", help="the .fmu to write (default: fmu/build/ReferencePlant.fmu)")
    reference.set_defaults(handler=export_reference_command)
    run = commands.add_parser("run", help="run a scenario (default: the paper's 1-2 upshift)")
    run.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO),
                     help="scenario TOML file, or a bundled scenario's name (dct-cosim scenarios lists them; "
                          "default: upshift_1_2)")
    run.add_argument("--out", help="result folder (default: results/<scenario name>)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--format", type=_formats, default=None,
                     help="time series files, comma-separated from csv, npz, mf4 (ASAM MDF4) "
                          f"(default: csv,npz; npz for a drive cycle or a run of more than {CSV_ROWS:,} samples)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--rating", metavar="FILE", default=None,
                     help="a rating model (TOML: per event class and feature, points [[value, grade], ...] and "
                          "their source) that grades each driveability event 1-10 (default: events and features "
                          "only, unrated: docs/driveability.md)")
    run.add_argument("--coupling", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                     help="how the blocks pass values in a step: the controller acts on the plant's outputs at once "
                          "(gauss-seidel, the default) or one step later, as a parallel FMI master does (jacobi, "
                          "what libcosim gives the closed-loop SSP)")
    run.add_argument("--plant", default="fmu", metavar="fmu|reference|PATH.fmu",
                     help="the project's Modelica FMU (default), the paper's equations in Python, or another "
                          "plant FMU that offers the contract (dct_cosim.contract)")
    run.set_defaults(handler=run_command)
    compare = commands.add_parser("compare",
                                  help="compare two result folders, or a result and a measured CSV or MDF4 log")
    compare.add_argument("first", help="result folder, .npz or .csv (the reference side)")
    compare.add_argument("second", help="result folder, .npz, .csv or .mf4")
    compare.add_argument("--map",
                         help="TOML column/channel mapping for a foreign CSV or MDF4 log as the second side")
    compare.add_argument("--signals", help="comma-separated signals (default: the main speeds)")
    compare.add_argument("--driveability", action="store_true",
                         help="also find each side's driveability events and features (docs/driveability.md): "
                              "the pedal (throttle) and vehicle_speed are needed, a shift is read from the gear "
                              "selections and clutch capacities where a side has them")
    compare.add_argument("--rating", metavar="FILE", help="with --driveability: the rating model that grades them")
    compare.add_argument("--tolerance", help="TOML of bands per signal: [engine_speed] rms = 0.02, max = 0.05")
    compare.add_argument("--out", help="folder for comparison.json and comparison.png")
    compare.add_argument("--align", type=_alignment, help="SIGNAL=VALUE: move the second side in time so that "
                         "SIGNAL first crosses VALUE when it does in the first (a shift start, a trigger)")
    compare.set_defaults(handler=compare_command)
    sweep = commands.add_parser("sweep", help="run a sweep of calibration/vehicle parameters")
    sweep.add_argument("sweep", help="sweep TOML file")
    sweep.add_argument("--out", help="result folder (default: results/sweep_<name>)")
    sweep.add_argument("--workers", type=_workers, default=None, help="local worker processes (default 1)")
    sweep.add_argument("--scheduler", help="address of a Dask scheduler (tcp://host:8786) instead of local workers")
    sweep.add_argument("--resume", action="store_true", help="continue a sweep whose table exists")
    sweep.set_defaults(handler=sweep_command)
    calibrate = commands.add_parser("calibrate", help="optimise calibration values for a weighted objective")
    calibrate.add_argument("problem", help="calibration problem TOML file")
    calibrate.add_argument("--workers", type=_workers, default=None, help="local worker processes (default 1)")
    calibrate.add_argument("--scheduler", help="address of a Dask scheduler instead of local workers")
    calibrate.add_argument("--out", help="folder for the tuned calibration and its report "
                           "(default: results/calibrate_<problem name>)")
    calibrate.add_argument("--force", action="store_true", help="replace a tuned calibration already in --out")
    calibrate.set_defaults(handler=calibrate_command)
    design = commands.add_parser("design-schedule", help="write a car's calibration from a base one: its shift "
                                 "lines on the car's gearing and rev limit, its mass and clutch torques "
                                 "(docs/calibration.md)")
    design.add_argument("vehicle", help="the car's vehicle file")
    design.add_argument("--out", required=True, help="the calibration file to write")
    design.add_argument("--base-vehicle", help="the car the base calibration is for (default: the bundled Focus)")
    design.add_argument("--base-calibration", help="the base calibration (default: the bundled Focus's)")
    design.add_argument("--force", action="store_true", help="replace --out if it exists")
    design.set_defaults(handler=design_schedule_command)
    drives = commands.add_parser("drives", help="run seeded random drives and judge each by the invariants and "
                                 "the manoeuvre battery's criteria (exit 1 if any fails)")
    drives.add_argument("--count", type=_workers, default=100, help="number of drives (default %(default)s)")
    drives.add_argument("--first", type=int, default=0, help="seed of the first drive (default %(default)s)")
    drives.add_argument("--duration", type=float, default=25.0, help="seconds a drive lasts (default %(default)s)")
    drives.add_argument("--workers", type=_workers, default=None, help="local worker processes (default 1)")
    drives.add_argument("--out", help="folder for drives.json and each failed drive's scenario "
                        "(default: results/drives)")
    drives.add_argument("--quiet", action="store_true", help="print the table only")
    drives.add_argument("--vehicle", help="the car's vehicle file (default: the bundled Focus)")
    drives.add_argument("--calibration", help="its calibration file (default: the bundled Focus's)")
    drives.add_argument("--rating", metavar="FILE", help="a rating model: each drive's worst event by grade "
                                                         "(default: by peak jerk, unrated)")
    drives.set_defaults(handler=drives_command)
    baseline = commands.add_parser("baseline", help="run a suite of scenarios and store each case's metrics and "
                                   "signals as the baselines a check compares with (docs/ci.md)")
    baseline.add_argument("suite", help="suite TOML file")
    baseline.add_argument("--out", required=True, help="the baselines folder (new, empty, or earlier baselines: "
                          "replaced whole once all cases ran)")
    baseline.add_argument("--workers", type=_workers, default=None, help="local worker processes (default 1)")
    baseline.add_argument("--scheduler", help="address of a Dask scheduler instead of local workers")
    baseline.add_argument("--quiet", action="store_true", help="no line per case as it finishes")
    baseline.set_defaults(handler=baseline_command)
    check = commands.add_parser("check", help="run a suite and compare each case with its baseline: exit 0 all "
                                "within their bands, 1 some outside, 2 some could not run or be compared")
    check.add_argument("suite", help="suite TOML file")
    check.add_argument("--baselines", required=True, help="the folder dct-cosim baseline wrote")
    check.add_argument("--junit", metavar="FILE", help="write a JUnit XML report (a test case per scenario)")
    check.add_argument("--report", metavar="DIR", help="write report.md, report.html and plots of the cases "
                       "outside their bands")
    check.add_argument("--workers", type=_workers, default=None, help="local worker processes (default 1)")
    check.add_argument("--scheduler", help="address of a Dask scheduler instead of local workers")
    check.add_argument("--quiet", action="store_true", help="no line per case as it finishes")
    check.set_defaults(handler=check_command)
    scenarios = commands.add_parser("scenarios", help="list the bundled scenarios (run one by its name)")
    scenarios.set_defaults(handler=scenarios_command)
    init = commands.add_parser("init", help="copy the bundled scenarios, with their vehicles, calibrations, cycles, "
                               "sweeps and calibration problems, into a new folder to start your own")
    init.add_argument("folder", help="the folder to make (missing or empty; nothing in it is replaced)")
    init.set_defaults(handler=init_command)
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, raise_interrupted)
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        print("dct-cosim: interrupted (Ctrl-C)", file=sys.stderr)
        return 130
    except Interrupted as stop:
        print(f"dct-cosim: interrupted ({stop})", file=sys.stderr)
        return 143
    except (BuildError, ScenarioError, PlantError, ValueError, OSError) as error:  # SweepError is a ValueError
        print(f"dct-cosim: {error}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)


def _formats(text: str) -> tuple[str, ...]:
    from dct_cosim.analysis.results import FORMATS

    chosen = tuple(part.strip() for part in text.split(",") if part.strip())
    if not chosen or any(part not in FORMATS for part in chosen):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {', '.join(FORMATS)}, found {text!r}")
    return chosen


def _alignment(text: str) -> tuple[str, float]:
    signal_name, _, value = text.partition("=")
    try:
        return signal_name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected SIGNAL=VALUE (e.g. clutch2_torque=5), found {text!r}") from None


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number of worker processes >= 1, found {text!r}")
    return value


if __name__ == "__main__":
    sys.exit(main())
