"""The engine's warm-up: the oil's viscosity by Walther's relation, the friction and enrichment of a
cold engine, the heat account of the cooling network, and a cold start as a scenario sets it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from dct_cosim.cosim.master import run
from dct_cosim.inputs.scenario import ScenarioError, load_scenario
from dct_cosim.resources import SCENARIO_DIR

NU_40, NU_100, EXPONENT, REFERENCE = 60e-6, 10.5e-6, 0.24, 353.15   # the Engine's defaults


def walther(temperature: float) -> float:
    """ASTM D341: log10(log10(nu + 0.7)) linear in log10(T), nu in mm2/s, through the two points."""
    z40, z100 = (math.log10(math.log10(nu * 1e6 + 0.7)) for nu in (NU_40, NU_100))
    slope = (z40 - z100) / (math.log10(373.15) - math.log10(313.15))
    z = z40 - slope * (math.log10(temperature) - math.log10(313.15))
    return (10 ** (10**z) - 0.7) * 1e-6


def _idle(fmu, temperature: float, stop: float, outputs: list[str]) -> dict:
    return simulate_fmu(str(fmu()), stop_time=stop, output_interval=0.01, output=outputs,
                        start_values={"engineCooling.engineBlock.T": temperature, "engineCooling.oil.T": temperature})


def test_the_oil_viscosity_and_the_cold_friction_follow_walther(fmu):
    for temperature, expected in ((313.15, NU_40), (373.15, NU_100)):
        result = _idle(fmu, temperature, 0.01, ["engine.nu_oil"])
        assert result["engine.nu_oil"][0] == pytest.approx(expected, rel=1e-9)
    result = _idle(fmu, 295.15, 0.01, ["engine.nu_oil", "engine.friction_factor", "engine.enrichment"])
    assert result["engine.nu_oil"][0] == pytest.approx(walther(295.15), rel=1e-9)
    factor = (walther(295.15) / walther(REFERENCE)) ** EXPONENT
    assert result["engine.friction_factor"][0] == pytest.approx(factor, rel=1e-9)
    assert 1.5 < factor < 1.8                      # a cold engine's friction: 1.5-2 times a warm one's
    # enrichment: full (10 %) at 20 degC and below, none from 60 degC, linear between
    assert result["engine.enrichment"][0] == pytest.approx(1 + 0.1 * (333.15 - 295.15) / 40.0, rel=1e-12)
    # another oil, set as a parameter, reaches the relation (it is computed from the parameters at the start)
    thicker = simulate_fmu(str(fmu()), stop_time=0.01, output=["engine.nu_oil"],
                           start_values={"engine.nu_oil_40": 100e-6, "engineCooling.engineBlock.T": 313.15,
                                         "engineCooling.oil.T": 313.15})
    assert thicker["engine.nu_oil"][0] == pytest.approx(100e-6, rel=1e-9)


def test_the_cooling_network_keeps_its_heat_account(fmu):
    """Heat from the engine (the walls' share of the fuel, the friction work) = heat stored in the
    block and the oil + heat to ambient, over a minute of a cold engine idling."""
    names = ["engine.port_block.Q_flow", "engine.port_oil.Q_flow", "engineCooling.blockToAmbient.Q_flow",
             "engineCooling.sumpToAmbient.Q_flow", "engine_coolant_temperature", "engine_oil_temperature"]
    result = _idle(fmu, 283.15, 60.0, names)
    time = result["time"]
    heat_in = -np.trapezoid(result["engine.port_block.Q_flow"] + result["engine.port_oil.Q_flow"], time)
    to_ambient = np.trapezoid(result["engineCooling.blockToAmbient.Q_flow"]
                              + result["engineCooling.sumpToAmbient.Q_flow"], time)
    stored = 60e3 * (result["engine_coolant_temperature"][-1] - 283.15) \
        + 12e3 * (result["engine_oil_temperature"][-1] - 283.15)
    assert heat_in > 50e3                          # an idling engine heats itself: tens of kJ a minute
    assert stored + to_ambient == pytest.approx(heat_in, rel=2e-3)


def test_a_warm_engine_runs_on_its_maps_unchanged(fmu):
    result = simulate_fmu(str(fmu()), stop_time=10.0, output_interval=0.01,
                          output=["engine.friction_factor", "engine.enrichment", "engine_coolant_temperature"])
    assert np.all(result["engine.friction_factor"] == 1.0) and np.all(result["engine.enrichment"] == 1.0)
    assert np.all(np.abs(result["engine_coolant_temperature"] - 363.15) < 5.0)   # the thermostat holds it


def _scenario(tmp_path, extra: str):
    path = tmp_path / "cold.toml"
    path.write_text(f'''name = "cold"
vehicle = "{SCENARIO_DIR / 'vehicles' / 'focus.toml'}"
calibration = "{SCENARIO_DIR / 'calibration' / 'focus.toml'}"
duration_s = 3.0
[driver]
throttle = [[0.0, 0.0], [1.0, 0.0], [1.2, 0.3]]
{extra}''')
    return path


def test_a_cold_start_and_a_hot_day_as_a_scenario_sets_them(tmp_path, fmu):
    fmu()
    cold = load_scenario(_scenario(tmp_path, "[start]\nengine_temperature_C = -7.0\n"
                                              '[plant]\n"clutchThermal.T_ambient" = 313.15\n'))
    result = run(cold, progress=False)
    assert result.status == "ok", result.error
    assert result.signal("engine_coolant_temperature")[0] == pytest.approx(266.15)
    assert result.signal("engine_oil_temperature")[0] == pytest.approx(266.15)
    # the clutch parts start at the scenario's ambient, not the one the FMU was built with
    assert result.signal("housing_temperature")[0] == pytest.approx(313.15)
    assert result.signal("clutch1_temperature")[0] == pytest.approx(313.15)
    warm = run(load_scenario(_scenario(tmp_path, "")), progress=False)
    assert warm.signal("engine_coolant_temperature")[0] == pytest.approx(363.15)
    assert result.signal("fuel_mass")[-1] > 1.05 * warm.signal("fuel_mass")[-1]   # the cold engine burns more
    with pytest.raises(ScenarioError, match=r"key 'plant\.engineCooling\.T_start': expected nothing: "
                                            r"start\.engine_temperature_C sets it"):
        load_scenario(_scenario(tmp_path, "[start]\nengine_temperature_C = 20.0\n"
                                          '[plant]\n"engineCooling.T_start" = 300.0\n'))
    with pytest.raises(ScenarioError, match=r"key 'start\.engine_temperature_C': expected the engine's coolant"):
        load_scenario(_scenario(tmp_path, "[start]\nengine_temperature_C = 150.0\n"))


def test_a_cold_engine_idles_at_the_fast_idle_the_governor_law_says(fmu):
    # idling with both clutches open, the governor holds k (target - w) against the warm engine's
    # drag T0 + s w: the cold engine's extra friction it adds itself (the engine controller's
    # friction model), and its target is the idle raised by 300 rpm at 0 degC and below, none from
    # 60 degC, linear between. So the steady speed is (k target - T0) / (k + s) at any temperature
    # (within 5e-3 rad/s: between 0 and 60 degC the target moves as the coolant warms, 0.5 rad/s a
    # kelvin, and the speed follows it a few ms behind)
    k, w_idle, t0, slope, rise = 5.0, 83.78, 8.0, 0.025, 31.42
    for celsius in (-15.0, 0.0, 30.0, 45.0, 90.0):
        result = _idle(fmu, 273.15 + celsius, 5.0, ["engine_speed", "engine_coolant_temperature"])
        coolant = result["engine_coolant_temperature"][-1]
        target = w_idle + rise * min(1.0, max(0.0, (333.15 - coolant) / 60.0))
        assert result["engine_speed"][-1] == pytest.approx((k * target - t0) / (k + slope), abs=5e-3), celsius
    # and cold, the idle is where a production engine's fast idle is: 1000-1200 rpm
    assert 1000.0 < _idle(fmu, 273.15, 5.0, ["engine_speed"])["engine_speed"][-1] * 30 / math.pi < 1200.0
