"""Performance figures against analytic runs (constant acceleration), and the bundled road-test
scenarios through the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from dct_cosim.analysis.performance import QUARTER_MILE_M, ROLLOUT_M, acceleration_metrics, floored_span
from dct_cosim.resources import SCENARIO_DIR

PEDAL = [(0.0, 0.0), (1.0, 0.0), (1.1, 1.0)]   # floored (0.99) at 1.099 s


def test_the_floored_span_reads_the_pedal_table_linearly():
    assert floored_span(PEDAL, 30.0) == pytest.approx((1.099, 30.0), abs=1e-12)
    assert floored_span([(0.0, 0.2), (2.0, 1.0), (5.0, 1.0), (5.5, 0.0)], 10.0) == pytest.approx((1.975, 5.005),
                                                                                                 abs=1e-3)
    assert floored_span([(0.0, 0.3), (1.0, 0.9)], 10.0) is None


def test_a_standing_start_at_constant_acceleration():
    a, start = 3.0, 1.099
    time = np.arange(0.0, 30.0, 1e-3)
    speed = np.where(time > start, a * (time - start), 0.0)
    figures = acceleration_metrics(time, speed, PEDAL)
    # v = a t: 100 km/h after 27.78/a s; x = a t^2 / 2: the quarter mile after sqrt(2 x / a)
    assert figures["from_kmh"] == pytest.approx(0.0, abs=1e-9)
    assert figures["pedal_floored_s"] == pytest.approx(start, abs=1e-9)
    assert figures["100kmh_s"] == pytest.approx(100 / 3.6 / a, abs=2e-3)
    assert figures["60mph_s"] == pytest.approx(60 * 0.44704 / a, abs=2e-3)
    quarter = math.sqrt(2 * QUARTER_MILE_M / a)
    rollout = math.sqrt(2 * ROLLOUT_M / a)
    assert figures["quarter_mile_s"] == pytest.approx(quarter, abs=2e-3)
    assert figures["quarter_mile_kmh"] == pytest.approx(a * quarter * 3.6, abs=0.05)
    assert figures["100kmh_rollout_s"] == pytest.approx(100 / 3.6 / a - rollout, abs=2e-3)
    assert figures["160kmh_s"] == pytest.approx(160 / 3.6 / a, abs=2e-3)


def test_a_rolling_start_counts_from_its_speed_and_says_what_it_did_not_reach():
    a, start = 1.5, 1.099
    time = np.arange(0.0, 12.0, 1e-3)
    speed = 80 / 3.6 + np.where(time > start, a * (time - start), 0.0)
    figures = acceleration_metrics(time, speed, PEDAL)
    assert figures["from_kmh"] == pytest.approx(80.0, abs=1e-3)
    assert figures["120kmh_s"] == pytest.approx(40 / 3.6 / a, abs=2e-3)
    assert "quarter_mile_s" not in figures and "60mph_rollout_s" not in figures
    assert math.isnan(figures["160kmh_s"])        # 80 + 1.5 x 10.9 s x 3.6 = 139 km/h: not reached
    assert acceleration_metrics(time, speed, [(0.0, 0.3)]) is None


def test_the_road_test_scenarios_through_the_cli(tmp_path, fmu):
    fmu()
    for name in ("acceleration_focus_dps6", "kickdown_80_120_focus_dps6"):
        out = tmp_path / name
        done = subprocess.run([sys.executable, "-m", "dct_cosim", "run", str(SCENARIO_DIR / "cars" / f"{name}.toml"),
                               "--out", str(out)], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        figures = json.loads((out / "metrics.json").read_text())["acceleration"]
        # measured: 0-100 km/h 10.03 s, the quarter mile 17.46 s, 80-120 km/h 7.49 s; held within 5 %
        # (a road test's run-to-run spread), and above what the engine's power allows at all
        if name.startswith("acceleration"):
            # 1/2 m v^2 at 100 km/h over its 109 kW takes at least 5.5 s
            assert 5.5 < figures["100kmh_s"] and abs(figures["100kmh_s"] / 10.03 - 1.0) <= 0.05
            assert figures["60mph_s"] < figures["100kmh_s"]
            assert figures["quarter_mile_rollout_s"] < figures["quarter_mile_s"]
            assert abs(figures["quarter_mile_s"] / 17.46 - 1.0) <= 0.05
            assert "standing start: 0-60 mph" in done.stdout and "quarter mile" in done.stdout
        else:
            assert 75.0 < figures["from_kmh"] < 81.0 and abs(figures["120kmh_s"] / 7.49 - 1.0) <= 0.05
            assert "rolling start, pedal floored at" in done.stdout
