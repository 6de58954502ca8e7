"""The benchmark script keeps working (quick mode); its timings are not asserted."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

KEYS = {"upshift_wall_s", "realtime_factor", "fmu_share", "ratio_vs_reference", "ratio_vs_simulate_fmu",
        "ratio_vs_fmu_alone_from_c", "python_share_vs_fmu",
        "max_speed_error_rad_s", "batch_runs_per_s_1proc", "batch_runs_per_s_2proc", "sweep_overhead_share",
        "peak_rss_mb"}


def test_benchmark_quick_mode_reports_every_figure(fmu):
    fmu()
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "run.py"
    output = subprocess.run([sys.executable, str(script), "--quick", "--json"], capture_output=True, text=True,
                            check=True, timeout=600).stdout
    figures = json.loads(output)
    assert KEYS <= set(figures)
    assert all(isinstance(figures[key], float) and figures[key] > 0 for key in KEYS)
    # accuracy is a correctness property, not a timing: the speeds against a run at a tolerance of
    # 1e-8, measured 7.2e-4 rad/s (the integrator's error control), held within 5e-3
    assert figures["max_speed_error_rad_s"] < 5e-3
    # the integrator's own counts, read from the statistics the FMU logs when terminated
    counts = [figures[key] for key in ("fmu_evaluations", "fmu_internal_steps", "fmu_rejected_steps", "fmu_jacobians")]
    assert all(isinstance(count, int) for count in counts)
    assert counts[0] > counts[1] >= 10_000 > counts[2] and counts[3] > 0  # at least a step per 1 ms of 10 s
    # where a step's time goes, in parts that add up
    split = figures["detail"]["step_split_us"]
    parts = ("fmu_us", "controller_us", "driver_us", "master_monitor_recording_us")
    assert all(split[part] > 0 for part in parts[:3])
    assert abs(sum(split[part] for part in parts) - split["total_us"]) < 1e-6 * split["total_us"]
    # the long-run memory probe ran (a short run in quick mode) and said ok
    assert figures["detail"]["every_step_kept"]["5s"]["status"] == "ok"
    assert figures["every_step_kept_peak_rss_mb"]["5s"] > 0
