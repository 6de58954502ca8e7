"""`dct-cosim run`: the default scenario end to end, result files, and a failing run keeping its results."""

from __future__ import annotations

import json

import numpy as np
from fmpy import read_csv

from dct_cosim.cli import main
from dct_cosim.resources import SCENARIO_DIR


def test_default_run_writes_every_result(tmp_path, capsys, fmu):
    fmu()
    assert main(["run", "--out", str(tmp_path), "--quiet"]) == 0
    summary = capsys.readouterr().out
    assert "upshift_1_2: ok" in summary and "shift 1-2" in summary
    for name in ("timeseries.csv", "timeseries.npz", "inputs.csv", "metrics.json", "overview.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("peak_jerk_mps3", "vdv", "clutch1_energy_J", "clutch2_energy_J", "engine_flare_rpm",
                "min_engine_speed_rpm", "max_output_torque_Nm", "min_output_torque_Nm", "lock_time_s"):
        assert isinstance(metrics[key], float), key
    assert set(metrics["shifts"][0]) >= {"from_gear", "to_gear", "start_s", "torque_phase_s", "inertia_phase_s",
                                         "duration_s"}
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0]
    assert "engine_speed [rad/s]" in header and "output_shaft_torque [N.m]" in header
    binary = np.load(tmp_path / "timeseries.npz")
    csv = np.loadtxt(tmp_path / "timeseries.csv", delimiter=",", skiprows=1)
    assert np.array_equal(binary["engine_speed"], csv[:, 1])  # full precision in both
    inputs = read_csv(str(tmp_path / "inputs.csv"))
    assert inputs.dtype.names == ("time", "throttle", "clutch1_capacity", "clutch2_capacity", "gear_odd",
                                  "gear_even", "grade", "brake_torque", "engine_torque_max", "engine_torque_min")
    assert len(inputs) == len(binary["time"])


def test_failed_run_keeps_what_it_computed(tmp_path, capsys, fmu):
    fmu()
    # 5 t up a 50 % grade with the throttle closed and the anti-stall calibrated out: the creep
    # clutch drags the engine down towards a stall, a real failure of the run (the monitor names
    # the lugging before the plant's engine stalls)
    calibration = tmp_path / "no_anti_stall.toml"
    text = (SCENARIO_DIR / "calibration" / "focus.toml").read_text()
    assert "anti_stall_rpm = 700.0" in text
    calibration.write_text(text.replace("anti_stall_rpm = 700.0", "anti_stall_rpm = 200.0"))
    scenario = tmp_path / "stall.toml"
    scenario.write_text(f"""
name = "stall"
vehicle = "{SCENARIO_DIR / 'vehicles' / 'focus.toml'}"
calibration = "{calibration}"
duration_s = 6.0
schedule = false
[driver]
throttle = [[0.0, 0.0]]
[road]
grade = [[0.0, 0.5]]
extra_mass_kg = 5000.0
""")
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 1
    assert "lugging" in capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed" and "lugging" in metrics["error"]
    data = np.load(out / "timeseries.npz")
    assert 0 < data["time"][-1] < 6.0
    assert data["time"][-1] == metrics["simulated_s"]
    assert (out / "overview.png").stat().st_size > 0


def test_the_plot_process_draws_what_the_run_itself_would(fmu):
    from dct_cosim.analysis.results import Plotter, plot_all
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario

    result = run(load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml"), progress=False)
    with Plotter() as plotter:
        plotter.submit(result)
        drawn = plotter.collect(result)
    assert set(drawn) == {"overview.png"} and drawn == plot_all(result)
    assert drawn["overview.png"][:8] == b"\x89PNG\r\n\x1a\n"
