"""A production car's gearbox losses and turbocharger, run as a user runs a car: the tooth friction
and spin losses against their laws and the energy account, and the torque above the boost-free
curve building up with the boost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dct_cosim.analysis.metrics import energy_account
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.gearbox import SEVEN_SPEED
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

pytestmark = pytest.mark.fmu

ELANTRA = SCENARIO_DIR / "vehicles" / "elantra_2022_7dct.toml"
CALIBRATION = SCENARIO_DIR / "calibration" / "elantra_2022_7dct.toml"
RPM = math.pi / 30


def _scenario(folder, body: str):
    path = folder / "car.toml"
    path.write_text(f'name = "car"\nvehicle = "{ELANTRA}"\ncalibration = "{CALIBRATION}"\n'
                    "schedule = false\nrecord_step_s = 0.001\n" + body)
    return load_scenario(path)


@pytest.fixture(scope="module")
def plant(fmu):
    fmu(SEVEN_SPEED.model)
    instance = make_plant(model=SEVEN_SPEED.model)
    yield instance
    instance.close()


def test_gearbox_losses_follow_their_laws_and_the_energy_account_closes(tmp_path, plant):
    # cruising in 5th: the loss power is the meshes' share 1 - eta^2 of the power through them plus
    # each shaft's drag tau_0 tanh(w) + d w times its speed, and engine work = stored + dissipated
    # (the car leaves its output shaft's drag to the road load; given one here, so all three count)
    scenario = _scenario(tmp_path, "duration_s = 2.0\n[start]\ngear = 5\nvehicle_speed_kmh = 90.0\n"
                                   "[driver]\nthrottle = [[0.0, 0.25]]\n"
                                   '[plant]\n"outputShaftDrag.tau_0" = 1.7\n"outputShaftDrag.d" = 0.02\n')
    result = run(scenario, plant=plant, progress=False)
    assert result.status == "ok", result.error
    p = scenario.parameters  # (the vehicle file's with the scenario's [plant] keys over them)
    assert p["outputShaftDrag.tau_0"] == 1.7
    time, loss = result.time, result.signal("gearbox_loss")
    out_w, out_t = result.signal("output_shaft_speed"), result.signal("output_shaft_torque")

    def drag(name: str, w: np.ndarray) -> np.ndarray:
        return (p[f"{name}.tau_0"] * np.tanh(w) + p[f"{name}.d"] * w) * w

    expected = ((1 - p["meshLoss.eta_mesh"] ** 2) * np.abs(out_t) * np.tanh(out_w) * out_w
                + drag("solidShaftDrag", result.signal("solid_shaft_speed"))
                + drag("hollowShaftDrag", result.signal("hollow_shaft_speed")) + drag("outputShaftDrag", out_w))
    late = time > 1.0
    measured = np.gradient(loss, time)
    assert np.mean(measured[late]) == pytest.approx(np.mean(expected[late]), rel=2e-3)
    assert 200.0 < np.mean(expected[late]) < 2000.0   # a few hundred watts: a production gearbox's
    account = energy_account(result)
    assert abs(account["imbalance_ratio"]) < 1e-4
    assert loss[-1] - loss[0] > 0.02 * account["engine_work"]


def _tip_in(folder, plant, plant_keys: str = "") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    scenario = _scenario(folder, "duration_s = 4.0\n[start]\ngear = 3\nvehicle_speed_kmh = 40.0\n"
                                 "[driver]\nthrottle = [[0.0, 0.05], [0.499, 0.05], [0.5, 1.0]]\n" + plant_keys)
    result = run(scenario, plant=plant, progress=False)
    assert result.status == "ok", result.error
    p = scenario.vehicle.parameters
    knots = np.array([p[f"engine.fullLoad.knots[{i}]"] for i in range(1, 9)])
    full = np.interp(result.signal("engine_speed"), knots, [p[f"engine.fullLoad.values[{i}]"] for i in range(1, 9)])
    share = np.interp(result.signal("engine_speed"), knots,
                      [p[f"engine.boostFreeShare.values[{i}]"] for i in range(1, 9)])
    return result.time, result.signal("engine_torque") / full, share


def test_a_turbo_engines_torque_above_its_boost_free_curve_waits_for_the_boost(tmp_path, plant):
    time, turbo, share = _tip_in(tmp_path, plant)
    # the same engine without a turbocharger's lag: every share of its full load boost-free
    _, natural, _ = _tip_in(tmp_path, plant, '[plant]\n"engine.boostFreeShare.values" = '
                                                   "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n")

    def reaches(fraction: np.ndarray, level: float) -> float:
        return float(time[np.argmax((time > 0.5) & (fraction >= level))] - 0.5)

    # the same pedal step and the same tip-in shaping by the controller; the boost then takes its own
    # time (measured: 90 % of full load 0.78 s after the step without the lag, 1.60 s with it)
    assert reaches(natural, 0.9) < 1.0
    assert reaches(turbo, 0.9) > reaches(natural, 0.9) + 0.4
    assert reaches(turbo, 0.9) < 3.0   # but it comes: full load within seconds
    # when the boost-free engine has its torque, the turbo engine is still building towards it
    at = np.argmax((time > 0.5) & (natural >= 0.9))
    assert turbo[at] < 0.8 and turbo[at] > share[at] - 0.05
    assert np.max(turbo[time > 3.0]) > 0.97
