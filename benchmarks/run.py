"""Speed benchmark: the 1-2 upshift on the FMU plant against the alternatives, accuracy, batch throughput.

    python benchmarks/run.py            # full run, human-readable
    python benchmarks/run.py --json     # machine output
    python benchmarks/run.py --quick    # one repeat and a small batch (CI keeps it working)

Figures are medians over repeats in one process. Timings are not asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import re
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from dct_cosim import compilation  # noqa: E402
from dct_cosim.contract import INPUTS, OUTPUTS  # noqa: E402
from dct_cosim.cosim.master import make_plant, run  # noqa: E402
from dct_cosim.inputs.scenario import load_scenario  # noqa: E402
from dct_cosim.plants.build import build_fmu  # noqa: E402
from dct_cosim.plants.plant import FmuPlant  # noqa: E402
from dct_cosim.plants.reference import ReferencePlant  # noqa: E402
from dct_cosim.resources import SCENARIO_DIR  # noqa: E402
from dct_cosim.studies.executors import Executor  # noqa: E402

SPEEDS = ["engine_speed", "clutch_input_speed", "solid_shaft_speed", "hollow_shaft_speed", "output_shaft_speed",
          "wheel_speed"]


class TimedPlant:
    """Wraps a plant and adds up the time spent inside its step (the FMU calls)."""

    def __init__(self, plant, keep: bool = False) -> None:
        self.plant = plant
        self.step_time = 0.0
        self.durations: list[float] | None = [] if keep else None

    def __getattr__(self, name):
        return getattr(self.plant, name)

    def step(self, inputs, step_size):
        start = time.perf_counter()
        values = self.plant.step(inputs, step_size)
        spent = time.perf_counter() - start
        self.step_time += spent
        if self.durations is not None:
            self.durations.append(spent)
        return values


def step_times(plant, paths: list[Path], repeats: int = 2) -> dict:
    """p50, p99 and the worst of single doSteps (us) over whole scenarios: what a real-time master
    must budget for one 1 ms communication step. Each scenario runs `repeats` times, the same
    steps each time (a run is deterministic), and each step counts with its least time: the work
    of the step, not the machine's interruptions (a shared 2-core machine preempts a process
    for milliseconds now and then); the single worst time measured is reported too."""
    least, raw_max = [], 0.0
    for path in paths:
        runs = []
        for _ in range(repeats):
            timed = TimedPlant(plant, keep=True)
            run(load_scenario(path), plant=timed, progress=False)
            runs.append(np.array(timed.durations) * 1e6)
        least.append(np.min(runs, axis=0))
        raw_max = max(raw_max, float(np.max(runs)))
    durations = np.concatenate(least)
    return {"steps": len(durations), "p50_us": float(np.percentile(durations, 50)),
            "p99_us": float(np.percentile(durations, 99)), "max_us": float(np.max(durations)),
            "raw_max_us": raw_max}


def integration_counts(scenario) -> dict:
    """What the FMU's integrator did over one run of the scenario, from the statistics it logs
    when terminated: counts, the same on any machine and in any spell, where wall times are not."""
    plant = FmuPlant(build_fmu(), INPUTS, OUTPUTS, logging=True)
    try:
        run(scenario, plant=plant, progress=False)
    finally:
        plant.close()
    for message in plant.messages:
        found = re.search(r"(\d+) internal steps \((\d+) rejected\), (\d+) Jacobians, (\d+) model evaluations", message)
        if found:
            steps, rejected, jacobians, evaluations = map(int, found.groups())
            return {"fmu_evaluations": evaluations, "fmu_internal_steps": steps, "fmu_rejected_steps": rejected,
                    "fmu_jacobians": jacobians}
    raise RuntimeError(f"the FMU logged no integration statistics: {plant.messages}")


def median_run(scenario, plant, repeats: int) -> tuple[float, float, object]:
    walls, shares, result = [], [], None
    for _ in range(repeats):
        timed = TimedPlant(plant)
        start = time.perf_counter()
        result = run(scenario, plant=timed, progress=False)
        wall = time.perf_counter() - start
        walls.append(wall)
        shares.append(timed.step_time / wall)
    return statistics.median(walls), statistics.median(shares), result


def step_split(scenario, result, wall: float, fmu_share: float, repeats: int) -> dict[str, float]:
    """Where a step's time goes (us a step): the FMU calls (timed in the run), the controller block
    and the driver block (each replayed over the run's recorded measurements, least of `repeats`),
    and the rest: the master's loop, the run-time monitor and the recording."""
    from dct_cosim.contract import Measurements
    from dct_cosim.cosim.master import controller_for, driver_for

    rows = [Measurements(*row.tolist()) for row in result.outputs]
    steps = len(rows) - 1
    controller_s = driver_s = math.inf
    for _ in range(max(repeats, 2)):
        controller, driver = controller_for(scenario), driver_for(scenario)
        pedals = [driver.step(0.0)] + [driver.step(k * scenario.step_s, rows[k].vehicle_speed) for k in range(steps)]
        driver = driver_for(scenario)
        start = time.perf_counter()
        for k in range(steps):
            driver.step(k * scenario.step_s, rows[k].vehicle_speed)
        driver_s = min(driver_s, time.perf_counter() - start)
        controller.start(pedals[0])
        start = time.perf_counter()
        for k in range(steps):
            controller.step(k * scenario.step_s, rows[k], pedals[k + 1])
        controller_s = min(controller_s, time.perf_counter() - start)
    total, fmu = wall / steps * 1e6, wall * fmu_share / steps * 1e6
    controller_us, driver_us = controller_s / steps * 1e6, driver_s / steps * 1e6
    return {"total_us": total, "fmu_us": fmu, "controller_us": controller_us, "driver_us": driver_us,
            "master_monitor_recording_us": total - fmu - controller_us - driver_us}


def replay(plant, inputs: np.ndarray, step: float) -> np.ndarray:
    """Open-loop replay of recorded inputs; returns the speeds at every step."""
    index = [plant.outputs.index(name) for name in SPEEDS]
    plant.start(start_inputs={"gear_odd": inputs[0, 3], "gear_even": inputs[0, 4]})
    return np.array([plant.step(row, step)[index] for row in inputs[:-1]])


def batch(runs: int, workers: int) -> float:
    """Runs per second for `runs` short upshifts with varied calibration (plants reused per worker)."""
    base = str(SCENARIO_DIR / "upshift_1_2_short.toml")
    rng = np.random.default_rng(3)
    values = [{"calibration.power_on_upshift.inertia_phase_design_s": float(a),
               "calibration.power_on_upshift.speed_pid.kp": float(b)}
              for a, b in zip(rng.uniform(0.45, 0.85, runs), rng.uniform(0.8, 3.0, runs), strict=True)]
    with Executor(workers=workers) as executor:
        executor.map(base, values[: max(workers, 1)])  # warm the workers (FMU loaded once per worker)
        start = time.perf_counter()
        rows = executor.map(base, values)
        wall = time.perf_counter() - start
    failed = sum(row["status"] != "ok" for row in rows)
    if failed:
        raise RuntimeError(f"{failed} batch runs failed")
    return runs / wall


def sweep_overhead(repeats: int) -> float:
    """Share of a sweep point's time (a 2 s upshift) that is not the run itself: loading the
    scenario with its values, the metrics, the row."""
    from dct_cosim.studies.executors import evaluate

    base = str(SCENARIO_DIR / "upshift_1_2_short.toml")
    evaluate(base, {})  # the worker's plant is loaded once
    shares = []
    for _ in range(repeats):
        start = time.perf_counter()
        row = evaluate(base, {})
        total = time.perf_counter() - start
        shares.append((total - row["wall_s"]) / total)
    return statistics.median(shares)


CYCLE_PROBE = """
import json, resource, sys, time
from dct_cosim.cosim.master import run
from dct_cosim.inputs.scenario import load_scenario
scenario = load_scenario(sys.argv[1])
scenario.duration_s = float(sys.argv[2])
start = time.perf_counter()
result = run(scenario, progress=False)
print(json.dumps({"wall_s": time.perf_counter() - start, "status": result.status,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


LONG_PROBE = """
import json, resource, sys, tempfile, time
from dct_cosim.cosim.master import run
from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.analysis.results import write_results
from dct_cosim.inputs.scenario import load_scenario
scenario = load_scenario(sys.argv[1])
scenario.duration_s = float(sys.argv[2])
scenario.record_step_s = scenario.step_s
start = time.perf_counter()
result = run(scenario, progress=False)
metrics = compute_metrics(result)
with tempfile.TemporaryDirectory() as folder:
    write_results(result, folder + "/out", metrics, plots=True, formats=("npz",))
print(json.dumps({"wall_s": time.perf_counter() - start, "status": result.status,
                  "spilled": result.output_samples.spilled,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def long_run(duration_s: float) -> dict:
    """Peak memory of a run that keeps every 1 ms step (the WLTC 3b driven for `duration_s`), with
    its metrics and its results written (NPZ and the plots), in a fresh process: flat in the
    run's length once the samples go to disk."""
    import subprocess
    import sys

    text = subprocess.run([sys.executable, "-c", LONG_PROBE, str(SCENARIO_DIR / "wltc3b.toml"), str(duration_s)],
                          check=True, capture_output=True, text=True).stdout
    return json.loads(text)


def cycle_run(duration_s: float) -> dict:
    """Wall time and peak memory of the WLTC 3b driven for `duration_s`, in a fresh process."""
    import subprocess
    import sys

    text = subprocess.run([sys.executable, "-c", CYCLE_PROBE, str(SCENARIO_DIR / "wltc3b.toml"), str(duration_s)],
                          check=True, capture_output=True, text=True).stdout
    return json.loads(text)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("--quick", action="store_true", help="one repeat, accuracy over 3 s, a batch of 8 (for CI)")
    args = parser.parse_args()
    repeats = 1 if args.quick else 5
    batch_runs = 8 if args.quick else 64

    scenario = load_scenario(SCENARIO_DIR / "upshift_1_2.toml")
    with make_plant() as plant:
        run(scenario, plant=plant, progress=False)  # warm up
        wall, fmu_share, result = median_run(scenario, plant, repeats)
        split = step_split(scenario, result, wall, fmu_share, repeats)
        # accuracy over the whole run, or over the launch (first 3 s) in quick mode
        inputs = result.inputs[:3001] if args.quick else result.inputs
        loose = replay(plant, inputs, scenario.step_s)
        # the whole drive and the battery of manoeuvres (quick mode: three of them)
        battery = sorted((SCENARIO_DIR / "battery").glob("*.toml"))
        worst = step_times(plant, battery[:3] if args.quick else [SCENARIO_DIR / "whole_drive.toml", *battery])
    with make_plant(tolerance=1e-8) as tight_plant:
        tight = replay(tight_plant, inputs, scenario.step_s)
    max_speed_error = float(np.max(np.abs(loose - tight)))
    counts = integration_counts(scenario)

    reference = ReferencePlant(scenario.vehicle.parameters)
    reference_wall, _, reference_result = median_run(scenario, reference, 1 if args.quick else 3)
    fine = ReferencePlant(scenario.vehicle.parameters, substeps=32)
    reference_error = float(np.max(np.abs(replay(reference, inputs, scenario.step_s)
                                          - replay(fine, inputs, scenario.step_s))))

    from fmpy import simulate_fmu

    table = np.zeros(len(result.time), dtype=[("time", float)] + [(name, float) for name in INPUTS])
    table["time"] = result.time
    for i, name in enumerate(INPUTS):
        table[name] = result.inputs[:, i]
    # (co-simulation, simulate_fmu, the FMU alone from C) run back to back, so that all three meet
    # the same spell of the machine. The FMU alone: the closed loop's inputs replayed in one call
    # into C, nothing between the steps, the limit of this design
    triples = []
    with make_plant() as plant:
        for _ in range(1 if args.quick else 5):
            start = time.perf_counter()
            run(scenario, plant=plant, progress=False)
            ours = time.perf_counter() - start
            start = time.perf_counter()
            simulate_fmu(str(build_fmu()), input=table, step_size=scenario.step_s, output_interval=scenario.step_s,
                         stop_time=scenario.duration_s, output=SPEEDS)
            theirs = time.perf_counter() - start
            plant.start(start_inputs={"gear_odd": result.inputs[0, 3], "gear_even": result.inputs[0, 4]})
            start = time.perf_counter()
            plant.replay(result.inputs[:-1], scenario.step_s)
            triples.append((ours, theirs, time.perf_counter() - start))
    simulate_wall = statistics.median(theirs for _, theirs, _ in triples)
    simulate_ratio = statistics.median(theirs / ours for ours, theirs, _ in triples)
    alone_wall = statistics.median(alone for _, _, alone in triples)
    alone_ratio = statistics.median(ours / alone for ours, _, alone in triples)

    # a drive cycle, whole and a sixth of it: memory must not grow with the length of the run
    cycles = {} if args.quick else {"wltc_300s": cycle_run(300.0), "wltc_1800s": cycle_run(1800.0)}
    # every step kept: in quick mode a short run, only that the probe works
    long_runs = {f"{d:g}s": long_run(d) for d in ((5.0,) if args.quick else (300.0, 3600.0))}

    overhead = sweep_overhead(3 if args.quick else 10)
    rate_1 = batch(batch_runs, 1)
    rate_2 = batch(batch_runs, 2)
    peak = max(resource.getrusage(who).ru_maxrss for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))

    figures = {
        "upshift_wall_s": wall,
        "realtime_factor": scenario.duration_s / wall,
        "fmu_share": fmu_share,
        "ratio_vs_reference": reference_wall / wall,
        "ratio_vs_simulate_fmu": simulate_ratio,
        "ratio_vs_fmu_alone_from_c": alone_ratio,
        "python_share_vs_fmu": (1 - fmu_share) / fmu_share,
        "max_speed_error_rad_s": max_speed_error,
        "batch_runs_per_s_1proc": rate_1,
        "batch_runs_per_s_2proc": rate_2,
        "sweep_overhead_share": overhead,
        "peak_rss_mb": peak / 1024,
        "do_step_p50_us": worst["p50_us"],
        "do_step_p99_us": worst["p99_us"],
        "do_step_max_us": worst["max_us"],
        "do_step_max_measured_us": worst["raw_max_us"],
        **counts,
        "wltc_wall_s": cycles.get("wltc_1800s", {}).get("wall_s"),
        "wltc_peak_rss_mb": cycles.get("wltc_1800s", {}).get("peak_rss_mb"),
        "every_step_kept_peak_rss_mb": {name: figure["peak_rss_mb"] for name, figure in long_runs.items()},
        "detail": {
            "every_step_kept": long_runs,
            "wltc_300s_peak_rss_mb": cycles.get("wltc_300s", {}).get("peak_rss_mb"),
            "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
            "repeats": repeats,
            "reference_wall_s": reference_wall,
            "reference_max_speed_error_rad_s": reference_error,
            "simulate_fmu_wall_s": simulate_wall,
            "fmu_alone_from_c_wall_s": alone_wall,
            "batch_runs": batch_runs,
            "batch_scaling": rate_2 / rate_1,
            "fmu_time_s": wall * fmu_share,
            "python_time_s": wall * (1 - fmu_share),
            "step_split_us": split,
            "controller": compilation.MODE,
        },
    }
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        detail = figures["detail"]
        print(f"1-2 upshift, 10 s simulated at a 1 ms step ({detail['machine']}, median of {repeats}):")
        print(f"  wall {wall:.3f} s = {figures['realtime_factor']:.0f} x real time; FMU calls {100 * fmu_share:.0f} %, "
              f"Python (controller, logging) {100 * (1 - fmu_share):.0f} %")
        print(f"  a step, {split['total_us']:.1f} us: FMU {split['fmu_us']:.1f}, "
              f"controller {split['controller_us']:.1f} ({compilation.MODE}), driver {split['driver_us']:.1f}, "
              f"master, monitor and recording "
              f"{split['master_monitor_recording_us']:.1f}")
        print(f"  reference plant (numpy RK4): {reference_wall:.3f} s, {figures['ratio_vs_reference']:.1f} x slower; "
              f"its max speed error {reference_error:.2e} rad/s")
        print(f"  fmpy simulate_fmu replaying the inputs: {simulate_wall:.3f} s, "
              f"{figures['ratio_vs_simulate_fmu']:.1f} x the co-simulation")
        print(f"  the FMU alone from C on the same inputs (the limit of this design): {alone_wall:.3f} s; the "
              f"closed loop takes {alone_ratio:.2f} x that; Python's part of a step "
              f"{figures['python_share_vs_fmu']:.2f} x the FMU calls")
        print(f"  FMU max speed error against tolerance 1e-8: {max_speed_error:.2e} rad/s")
        print(f"  FMU integration: {counts['fmu_evaluations']} model evaluations, {counts['fmu_internal_steps']} "
              f"internal steps ({counts['fmu_rejected_steps']} rejected), {counts['fmu_jacobians']} Jacobians")
        print(f"  batch of {batch_runs}: {rate_1:.1f} runs/s on 1 process, {rate_2:.1f} on 2 "
              f"(scaling {detail['batch_scaling']:.2f}); per-point overhead {100 * overhead:.1f} % of a 2 s upshift")
        print(f"  peak memory {figures['peak_rss_mb']:.0f} MB")
        print(f"  single doStep over the whole drive and the battery ({worst['steps']} steps, each its least of two "
              f"runs): p50 {worst['p50_us']:.0f} us, p99 {worst['p99_us']:.0f} us, max {worst['max_us']:.0f} us "
              f"(the single worst time measured {worst['raw_max_us']:.0f} us)")
        if cycles:
            print(f"  WLTC 3b (1800 s at 1 ms, outputs kept every 10 ms): {figures['wltc_wall_s']:.1f} s wall, "
                  f"peak memory {figures['wltc_peak_rss_mb']:.0f} MB ({detail['wltc_300s_peak_rss_mb']:.0f} MB "
                  "for 300 s of it)")
        print("  every 1 ms step kept, results written (WLTC 3b): " + ", ".join(
            f"{name} peak memory {figure['peak_rss_mb']:.0f} MB in {figure['wall_s']:.0f} s"
            + (" (samples on disk)" if figure["spilled"] else "") for name, figure in long_runs.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
