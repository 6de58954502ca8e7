"""What each command of the command line does (cli.py parses the arguments and calls these): each
takes the parsed arguments, calls the package's functions and returns the exit code."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
from pathlib import Path

from dct_cosim.contract import Plant
from dct_cosim.inputs.scenario import ScenarioError
from dct_cosim.plants.build import DEFAULT_MODEL, build_fmu
from dct_cosim.resources import BUILD_DIR

CSV_ROWS = 1_000_000  # samples a run's default CSV holds at most (16.7 min at 1 ms, about 780 MB)


def build_command(args: argparse.Namespace) -> int:
    platforms = tuple(args.platforms.split(",")) if args.platforms else None
    path = build_fmu(args.model, force=args.force, platforms=platforms, fmi_version=args.fmi)
    print(path)
    return 0


def ssp_command(args: argparse.Namespace) -> int:
    from dct_cosim.export.ssp import write_closed_loop_ssp, write_ssp

    platforms = tuple(args.platforms.split(",")) if args.platforms else None
    try:
        if args.closed_loop is not None:
            if args.vehicle:
                raise ValueError("--vehicle: the closed-loop system runs the scenario's own vehicle")
            from dct_cosim.inputs.scenario import load_scenario

            scenario = load_scenario(args.closed_loop)
            fmu = build_fmu(scenario.vehicle.gearbox.model, platforms=platforms)  # the FMU of the car's gearbox
            out = Path(args.out) if args.out else fmu.parent / f"{scenario.name}_closed_loop.ssp"
            path = write_closed_loop_ssp(args.closed_loop, fmu, out)
        else:  # the FMU of the first vehicle's gearbox (default the six speeds), a parameter set of each
            from dct_cosim.inputs.vehicle import load_vehicle

            model = load_vehicle(args.vehicle[0]).gearbox.model if args.vehicle else DEFAULT_MODEL
            fmu = build_fmu(model, platforms=platforms)
            path = write_ssp(fmu, Path(args.out) if args.out else fmu.with_suffix(".ssp"), args.vehicle)
    except (ValueError, ScenarioError) as error:
        print(f"dct-cosim: {error}", file=sys.stderr)
        return 2
    print(path)
    return 0


def export_command(args: argparse.Namespace) -> int:
    from dct_cosim.export import export_blocks
    from dct_cosim.inputs.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    out = Path(args.out) if args.out else BUILD_DIR / scenario.name
    for path in export_blocks(args.scenario, out).values():
        print(path)
    return 0


def export_reference_command(args: argparse.Namespace) -> int:
    from dct_cosim.export import export_reference_plant

    print(export_reference_plant(Path(args.out) if args.out else BUILD_DIR / "ReferencePlant.fmu", build_fmu()))
    return 0


def run_command(args: argparse.Namespace) -> int:
    from dct_cosim.analysis.results import Plotter, check_output_folder
    from dct_cosim.folders import output_lock
    from dct_cosim.inputs.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.rating is not None:  # read before the run: a bad file fails at once
        from dct_cosim.analysis.rating import load_rating_model

        args.rating = load_rating_model(args.rating)
    if args.plant not in ("fmu", "reference"):  # another plant FMU: it must offer the contract, said now
        from dct_cosim.contract import read_contract

        if not Path(args.plant).is_file():
            raise ValueError(f"--plant {args.plant}: no such FMU file (or give 'fmu' or 'reference')")
        read_contract(args.plant)
    suffix = {"fmu": "", "reference": "_reference"}.get(args.plant, "_" + Path(args.plant).stem)
    default_name = scenario.name + suffix
    out = check_output_folder(Path(args.out) if args.out else Path("results") / default_name)
    # the plots are drawn by a helper process that imports matplotlib while the run computes (or,
    # where no process can be started, by this one after the run)
    plotter = None
    if not args.no_plots:
        with contextlib.suppress(OSError):
            plotter = Plotter()
    with output_lock(out), plotter or contextlib.nullcontext():
        return _run_and_write(args, scenario, out, plotter)


def _run_and_write(args: argparse.Namespace, scenario, out: Path, plotter) -> int:
    from dct_cosim.analysis.metrics import compute_metrics
    from dct_cosim.analysis.results import write_results
    from dct_cosim.analysis.summary import summary_text
    from dct_cosim.cosim.master import run

    plant: Plant | None = None
    if args.plant == "reference":
        from dct_cosim.plants.reference import ReferencePlant

        plant = ReferencePlant(scenario.vehicle.parameters)
    elif args.plant != "fmu":
        from dct_cosim.cosim.master import make_plant

        plant = make_plant(args.plant)
    try:
        result = run(scenario, plant=plant, progress=None if not args.quiet else False, coupling=args.coupling)
    finally:
        if plant is not None:
            plant.close()
    long_run = len(result.times) > 50_000 and not args.quiet  # a drive cycle: say what happens after the run
    if long_run:
        print(f"post-processing {len(result.times)} samples: metrics ...", file=sys.stderr, flush=True)
    metrics = compute_metrics(result, *([args.rating] if args.rating is not None else []))
    if long_run:
        print("post-processing: writing the results and plots ...", file=sys.stderr, flush=True)
    with _deferred_signals() as received:  # what was computed is written whole, then the signal counts
        # a drive cycle's, or a long run's, hundreds of thousands of rows go to NPZ only unless CSV
        # is asked for (an hour at 1 ms is a 2.8 GB CSV)
        long = scenario.cycle is not None or len(result.times) > CSV_ROWS
        formats = args.format or (("npz",) if long else ("csv", "npz"))
        write_results(result, out, metrics, plots=not args.no_plots, formats=formats, plotter=plotter)
    print(summary_text(metrics))
    if metrics["coarse_samples"]:
        print(f"dct-cosim: note: {metrics['coarse_samples']}", file=sys.stderr)
    if received:
        print(f"dct-cosim: interrupted ({received[0]}) after the results were written", file=sys.stderr)
        return 143 if received[0] == "SIGTERM" else 130
    print(f"  results in {out}")
    if result.status != "ok":
        print(f"dct-cosim: run {result.status}: {result.error} (results up to t = {result.times.last:.3f} s kept)",
              file=sys.stderr)
        if result.status == "interrupted":
            return 143 if "SIGTERM" in (result.error or "") else 130
        return 1
    return 0


def compare_command(args: argparse.Namespace) -> int:
    import json

    from dct_cosim.analysis.compare import align, compare, load_bands, load_trace, write_comparison
    from dct_cosim.analysis.results import check_files_folder
    from dct_cosim.folders import output_lock

    inputs = tuple(p for p in (args.first, args.second, args.map, args.tolerance) if p)
    out = check_files_folder(args.out, inputs) if args.out else None
    first = load_trace(args.first)
    second = load_trace(args.second, args.map)
    if args.align:
        second = align(first, second, *args.align)
    signals = args.signals.split(",") if args.signals else None
    bands = load_bands(args.tolerance, signals) if args.tolerance else None
    report = compare(first, second, signals, bands)
    if args.driveability:  # each side's events and features (and grades), found by the same code
        from dct_cosim.analysis.driveability import trace_driveability
        from dct_cosim.analysis.rating import NO_RATING, load_rating_model

        model = load_rating_model(args.rating) if args.rating else NO_RATING
        report["driveability"] = {trace.label: trace_driveability(trace.time, trace.signals, trace.times,
                                                                   model=model)
                                  for trace in (first, second)}
    if out is not None:
        with output_lock(out):
            write_comparison(first, second, report, out)
    print(json.dumps(report, indent=2))
    return 0 if report["passed"] else 1


def sweep_command(args: argparse.Namespace) -> int:
    from dct_cosim.analysis.results import check_files_folder
    from dct_cosim.folders import output_lock
    from dct_cosim.studies.sweep import load_sweep, read_table, run_sweep

    sweep = load_sweep(args.sweep)
    out = check_files_folder(Path(args.out) if args.out else Path("results") / f"sweep_{sweep.path.stem}",
                             (sweep.path, sweep.base))
    scheduler = args.scheduler
    with output_lock(out):  # two sweeps into one folder would mix their tables
        table = run_sweep(sweep, out, workers=args.workers, scheduler=scheduler, resume=args.resume, progress=None)
    rows = read_table(table)
    failed = sum(row["status"] != "ok" for row in rows)
    print(f"sweep {sweep.path.name}: {len(rows)} of {len(sweep.runs)} runs in {table} ({failed} failed)")
    return 0


def calibrate_command(args: argparse.Namespace) -> int:
    from dct_cosim.analysis.results import check_files_folder
    from dct_cosim.folders import output_lock
    from dct_cosim.studies.calibrate import CalibrationFailed, calibrate, load_problem

    problem = load_problem(args.problem)
    out = check_files_folder(Path(args.out) if args.out else Path("results") / f"calibrate_{problem.path.stem}",
                             (problem.path, problem.base))
    try:
        with output_lock(out):
            report = calibrate(problem, out, workers=args.workers, scheduler=args.scheduler, force=args.force)
    except CalibrationFailed as failure:
        print(f"dct-cosim: calibration failed: {failure}", file=sys.stderr)
        return 1
    before, after = report["before"], report["after"]
    print(f"calibration {problem.path.name}: objective {before['objective']:.4f} -> {after['objective']:.4f} "
          f"in {report['evaluations']} runs")
    for name, a, b in zip(report["parameters"], before["values"], after["values"], strict=True):
        print(f"  {name}: {a:.4g} -> {b:.4g}")
    for metric in ("shift_duration_s", "shift_peak_jerk_mps3", "clutch_energy_J", "engine_flare_rpm",
                   "torque_phase_min_output_torque_ratio"):
        print(f"  {metric}: {before['metrics'][metric]:.4g} -> {after['metrics'][metric]:.4g}")
    print(f"  new calibration: {report['calibration_written']}")
    return 0


def scenarios_command(args: argparse.Namespace) -> int:
    import tomllib

    from dct_cosim.resources import SCENARIO_DIR, bundled_scenarios

    print(f"bundled scenarios in {SCENARIO_DIR} (run one by its name: dct-cosim run NAME; "
          "copy them all to start your own: dct-cosim init DIR)")
    for path in bundled_scenarios():
        name = path.relative_to(SCENARIO_DIR).with_suffix("").as_posix()
        description = tomllib.loads(path.read_text(encoding="utf-8-sig")).get("description", "")
        print(f"  {name:42s} {description}")
    return 0


def init_command(args: argparse.Namespace) -> int:
    from dct_cosim.resources import copy_scenarios

    copy_scenarios(Path(args.folder))
    print(f"the bundled scenarios, vehicles, calibrations, cycles, sweeps and calibration problems copied to "
          f"{args.folder}; run one with: dct-cosim run {Path(args.folder) / 'upshift_1_2.toml'}")
    return 0


def _drive_car(args: argparse.Namespace) -> tuple[str, str]:
    """The car the random drives run on, its files read once up front: (vehicle, calibration)."""
    from dct_cosim.inputs.calibration_file import load_calibration
    from dct_cosim.inputs.vehicle import load_vehicle
    from dct_cosim.studies.random_drives import DEFAULT_CALIBRATION, DEFAULT_VEHICLE

    vehicle = Path(args.vehicle or DEFAULT_VEHICLE).resolve()
    calibration = Path(args.calibration or DEFAULT_CALIBRATION).resolve()
    load_calibration(calibration, load_vehicle(vehicle))
    return str(vehicle), str(calibration)


def design_schedule_command(args: argparse.Namespace) -> int:
    from dct_cosim.inputs.calibration_file import load_calibration
    from dct_cosim.inputs.schedule_design import design_for
    from dct_cosim.inputs.vehicle import load_vehicle
    from dct_cosim.studies.random_drives import DEFAULT_CALIBRATION, DEFAULT_VEHICLE

    out = Path(args.out)
    if out.exists() and not args.force:
        print(f"dct-cosim: --out {args.out}: exists; give --force to replace it", file=sys.stderr)
        return 2
    vehicle = load_vehicle(args.vehicle)
    base_vehicle = load_vehicle(args.base_vehicle or DEFAULT_VEHICLE)
    base_calibration = Path(args.base_calibration or DEFAULT_CALIBRATION).resolve()
    load_calibration(base_calibration, base_vehicle)   # a bad base is said before anything is written
    design = design_for(vehicle, base_vehicle, base_calibration, out)
    load_calibration(out, vehicle)
    print(f"{out}: the shift lines of {base_calibration.name} on {vehicle.path.name}'s gearing; the rev limiter "
          f"moved {len(design.limited)} of them" + "".join(f"\n  {line}" for line in design.limited))
    return 0


def drives_command(args: argparse.Namespace) -> int:
    import json

    from dct_cosim.analysis.results import check_files_folder
    from dct_cosim.files import write_atomic
    from dct_cosim.folders import output_lock
    from dct_cosim.studies.random_drives import DriveRanges, failure_table, run_drives, write_drive

    given = args.out or "results/drives"
    out = check_files_folder(given)  # a symlink followed, a file or a run's result folder refused
    if out.is_dir() and any(out.iterdir()) and not (out / "drives.json").is_file():
        print(f"dct-cosim: --out {given}: holds files that are not random drives' (no drives.json); "
              "choose another", file=sys.stderr)
        return 2
    vehicle, calibration = _drive_car(args)  # a bad file is said now, not in every drive
    rating = None
    if args.rating:
        from dct_cosim.analysis.rating import load_rating_model

        rating = load_rating_model(args.rating)
    seeds = list(range(args.first, args.first + args.count))
    outcomes = []
    with output_lock(out):
        for outcome in run_drives(seeds, args.workers or 1, DriveRanges(duration_s=args.duration), vehicle,
                                  calibration, rating):
            outcomes.append(outcome)
            if outcome.violations and not args.quiet:
                print(f"drive {outcome.seed}: {'; '.join(outcome.violations)}")
        out.mkdir(parents=True, exist_ok=True)
        failed = [o for o in outcomes if o.violations]
        for outcome in failed:  # each failure kept as a scenario a user can run again
            write_drive(outcome.document, out / f"{outcome.document['name']}.toml")
        table = failure_table(outcomes)
        report = {"drives": len(outcomes), "failed": len(failed), "duration_s": args.duration,
                  "vehicle": vehicle, "calibration": calibration,
                  "failures_by_cause": {cause: {"count": len(s), "seeds": s} for cause, s in table.items()},
                  "outcomes": [{"seed": o.seed, "status": o.status, "violations": o.violations,
                                "worst_event": o.worst_event}
                               for o in sorted(outcomes, key=lambda o: o.seed)]}
        write_atomic(out / "drives.json", (json.dumps(report, indent=1) + "\n").encode())
    print(f"{len(outcomes) - len(failed)} of {len(outcomes)} random drives ok; results in {given}")
    for cause, seeds_of in sorted(table.items(), key=lambda item: -len(item[1])):
        print(f"  {len(seeds_of):5d}  {cause}")
    return 1 if failed else 0


def baseline_command(args: argparse.Namespace) -> int:
    from dct_cosim.studies.suites.file import load_suite
    from dct_cosim.studies.suites.runs import BASELINE_FOLDER, run_cases, write_baselines

    suite = load_suite(args.suite)
    BASELINE_FOLDER.check(args.out)  # said before any run, not after them
    runs = run_cases(suite, args.workers, args.scheduler, progress=not args.quiet)
    broken = {name: run.problem for name, run in runs.items() if run.problem is not None}
    if broken:  # a baseline of a case that did not run would hold nothing to compare with
        for name, problem in broken.items():
            print(f"dct-cosim: {name}: could not run: {problem}", file=sys.stderr)
        print(f"dct-cosim: no baselines written: {len(broken)} of {len(runs)} cases could not run", file=sys.stderr)
        return 2
    write_baselines(suite, runs, args.out)
    failed = [name for name, run in runs.items() if run.status != "ok"]
    print(f"baselines of {len(runs)} cases of {suite.path.name} in {args.out}"
          + (f" ({len(failed)} ran but did not end ok, kept as they are: {', '.join(failed[:5])})" if failed else ""))
    return 0


def check_command(args: argparse.Namespace) -> int:
    from dct_cosim.studies.suites.check import check_suite
    from dct_cosim.studies.suites.file import load_suite
    from dct_cosim.studies.suites.report import REPORT_FOLDER, write_junit, write_report

    suite = load_suite(args.suite)
    if args.junit is not None and Path(args.junit).is_dir():
        raise OSError(f"--junit {args.junit}: is a folder, expected the XML file to write")
    if args.report is not None:
        REPORT_FOLDER.check(args.report)
    report = check_suite(suite, args.baselines, args.workers, args.scheduler, progress=not args.quiet)
    if args.junit is not None:
        write_junit(report, args.junit)
    if args.report is not None:
        write_report(report, args.report)
    for verdict in report.verdicts:
        if verdict.outcome != "passed":
            print(f"{verdict.outcome.upper()} {verdict.name}: {verdict.message}")
    print(f"check {suite.path.name}: {report.count('passed')} of {len(report.verdicts)} cases within their bands, "
          f"{report.count('failed')} outside, {report.count('error')} errors ({report.wall_s:.1f} s)")
    return report.exit_code


CSV_ROWS = 1_000_000  # samples a run's default CSV holds at most (16.7 min at 1 ms, about 780 MB)




@contextlib.contextmanager
def _deferred_signals():
    """SIGINT and SIGTERM noted, not acted on, while the block runs."""
    received: list[str] = []

    def note(signum, frame):
        received.append("SIGTERM" if signum == signal.SIGTERM else "SIGINT (Ctrl-C)")

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
