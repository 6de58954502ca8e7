"""The Driveline plant at the edges a real car reaches: engine limits and maps, wheel brakes,
reverse, clutch heat and friction, judder, and the FMU interface's guards."""

from __future__ import annotations

import copy
import math
import time as clock

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.linalg import expm

from dct_cosim.analysis.metrics import compute_metrics
from dct_cosim.contract import INPUTS
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.inputs.vehicle import load_vehicle
from dct_cosim.plants.plant import FmuPlant, PlantError
from dct_cosim.resources import SCENARIO_DIR

RPM = math.pi / 30
VEHICLE = load_vehicle(SCENARIO_DIR / "vehicles" / "focus.toml")
NO_LIMIT = 1000.0


def _array(name: str) -> np.ndarray:
    p = VEHICLE.parameters
    if f"{name}[1]" in p:
        return np.array([p[f"{name}[{i}]"] for i in range(1, 100) if f"{name}[{i}]" in p])
    rows = max(int(k[len(name) + 1:].split(",")[0]) for k in p if k.startswith(name + "["))
    return np.array([[p[f"{name}[{i},{j}]"] for j in range(1, 100) if f"{name}[{i},{j}]" in p]
                     for i in range(1, rows + 1)])


def _bilinear(knots_1, knots_2, values, u1, u2) -> float:
    by_row = [float(np.interp(u2, knots_2, row)) for row in values]
    return float(np.interp(u1, knots_1, by_row))


def _inputs(throttle=0.0, clutch1=0.0, clutch2=0.0, gear_odd=1, gear_even=0, grade=0.0, brake=0.0):
    return [throttle, clutch1, clutch2, gear_odd, gear_even, grade, brake, NO_LIMIT, -NO_LIMIT]


def _moving_in_first(kmh: float) -> dict[str, float]:
    wheel = kmh / 3.6 / VEHICLE["vehicle.r_tire"]
    engine = wheel * VEHICLE["i1"] * VEHICLE["ia1"]
    return {"vehicle.w": wheel, "outputShaft.w": wheel, "engine.w": engine, "clutchInput.w": engine,
            "solidShaft.w": engine, "sync1.dog": 1.0}


@pytest.fixture(scope="module")
def plant(fmu):
    names = ["engine_speed", "engine_torque", "vehicle_speed", "engine_stalled", "engine_fuel_cut", "fuel_flow",
             "vehicle.height", "wheel_brake_torque", "clutch1_slip_speed", "output_shaft_torque"]
    with FmuPlant(fmu(), INPUTS, names) as instance:
        yield instance


def _drive(plant, inputs, seconds, parameters=None, states=None, step=1e-3):
    first = inputs(0.0)
    plant.start(parameters or VEHICLE.parameters, start_inputs={"gear_odd": first[3], "gear_even": first[4]},
                start_states=states)
    n = int(round(seconds / step))
    return np.arange(1, n + 1) * step, np.array([plant.step(inputs(k * step), step) for k in range(n)])


def test_wide_open_throttle_in_first_holds_at_the_rev_limiter(plant):
    limit = VEHICLE["engine.w_limit"]
    time, out = _drive(plant, lambda t: _inputs(throttle=1.0, clutch1=600.0), 5.0, states=_moving_in_first(30.0))
    engine = out[:, 0]
    assert np.max(engine) <= limit + 100 * RPM
    settled = time > 4.0
    assert abs(np.mean(engine[settled]) - limit) <= 0.02 * limit
    assert np.max(out[:, 4]) > 0.9  # the fuel was cut
    # never more power than the full-load curve has to give
    speeds = np.union1d(np.linspace(0.0, 800.0, 80001), _array("engine.fullLoad.knots"))
    peak = np.max(np.interp(speeds, _array("engine.fullLoad.knots"), _array("engine.fullLoad.values")) * speeds)
    assert np.max(out[:, 1] * engine) <= peak * (1 + 1e-6)


def test_part_load_torque_follows_the_maps_through_the_manifold_and_induction_lags(plant):
    # the torque the pedal map asks for reaches the crankshaft through the manifold's filling
    # (time constant 4 pi V_m/(eta_v V_d w)) and the induction delay (phi/w), two first-order lags
    # integrated here exactly over each step from the recorded speed; fuel from the fuel flow map
    pedal = [(0.0, 0.1), (2.0, 0.3), (4.0, 0.6)]
    step = 1e-3

    def throttle(t):
        return [p for start, p in pedal if t >= start][-1]

    time, out = _drive(plant, lambda t: _inputs(throttle=throttle(t), clutch1=600.0), 6.0,
                       states=_moving_in_first(20.0), step=step)
    drag0, slope = VEHICLE["engine.T_drag_0"], VEHICLE["engine.T_drag_slope"]
    full_w, full_t = _array("engine.fullLoad.knots"), _array("engine.fullLoad.values")
    map_w, map_p, fraction = _array("engine.partLoad.knots_1"), _array("engine.partLoad.knots_2"), _array(
        "engine.partLoad.values")
    fuel_w, fuel_t, fuel_map = _array("engine.fuelMap.knots_1"), _array("engine.fuelMap.knots_2"), _array(
        "engine.fuelMap.values")
    filling = 4 * math.pi * VEHICLE["engine.V_manifold"] / (VEHICLE["engine.eta_volumetric"]
                                                           * VEHICLE["engine.V_displacement"])
    manifold = cylinder = 0.0  # the start's charge (the start states leave it empty)
    phi = VEHICLE["engine.phi_induction"]
    w = _moving_in_first(20.0)["engine.w"]
    lags = []
    for k in range(len(time)):
        # exact over the step for a constant target and speed: m' = -m/t1, c' = (m - c)/t2 about
        # the target gives c(h) = c0 e^(-h/t2) + m0 t1/(t1 - t2) (e^(-h/t1) - e^(-h/t2))
        target = _bilinear(map_w, map_p, fraction, w, throttle(time[k] - step))
        a, b = math.exp(-step * w / filling), math.exp(-step * w / phi)
        m0, c0 = manifold - target, cylinder - target
        manifold = target + m0 * a
        cylinder = target + c0 * b + m0 * filling / (filling - phi) * (a - b)
        w = out[k, 0]
        lags.append(cylinder)
    checked = 0
    for k in range(len(time)):
        w, torque = out[k, 0], out[k, 1]
        full = float(np.interp(w, full_w, full_t))
        drag = -(drag0 * math.tanh(w) + slope * w)
        demand = drag + lags[k] * (full - drag)
        assert torque == pytest.approx(demand, rel=0.01, abs=0.3), time[k]
        flow = 1e-3 * _bilinear(fuel_w, fuel_t, fuel_map, w, max(torque, fuel_t[0]))  # the map is in g/s
        if demand <= 0.0 and w > 1200 * RPM:  # the model's overrun cut speed
            flow = 0.0  # (the manifold still empty: the overrun fuel cut)
        assert out[k, 5] == pytest.approx(flow, rel=0.01)
        checked += 1
    assert checked > 5000
    # the lag is there: 20 ms after the pedal steps the torque has gone well under a fifth of the way
    for start, value in pedal[1:]:
        k = int(round((start + 0.02) / step)) - 1
        before = out[int(round(start / step)) - 2, 1]
        w = out[k, 0]
        full = float(np.interp(w, full_w, full_t))
        drag = -(drag0 * math.tanh(w) + slope * w)
        static = drag + _bilinear(map_w, map_p, fraction, w, value) * (full - drag)
        assert out[k, 1] - before < 0.2 * (static - before)
    # a torque-based pedal: 10 % pedal is about 10 % of full load, not the drag blend's few N.m
    early = (time > 0.5) & (time < 1.9)
    assert np.all(out[early, 1] > 0.08 * np.interp(out[early, 0], full_w, full_t))


def test_engine_stalls_below_the_stall_speed_and_stops(plant):
    stall = VEHICLE["engine.w_stall"]
    # the car held by its brakes while the clutch closes on the idling engine
    time, out = _drive(plant, lambda t: _inputs(clutch1=min(300.0, 600.0 * t) if t < 1.5 else 0.0, brake=4000.0),
                       5.0)
    stalled = out[:, 3] > 0.5
    assert stalled[-1]
    first = np.argmax(stalled)
    assert out[first, 0] < stall + 1.0  # reported when the speed went below the stall speed
    # the clutch open again: the stalled engine comes to rest by its own drag and stays there
    after = time > 2.5
    assert np.all(np.abs(out[after, 0]) < 0.5) and abs(out[-1, 0]) < 1e-3
    assert np.all(out[stalled & (time > time[first] + 0.2), 5] < 1e-8)  # no fuel once the combustion died


def test_brake_holds_the_car_on_a_20_percent_grade_then_it_rolls_back(plant):
    grade = 0.2
    release = 30.0
    time, out = _drive(plant, lambda t: _inputs(gear_odd=0, grade=grade, brake=3000.0 if t < release else 0.0),
                       release + 3.0, step=2e-3)
    sin_a = grade / math.sqrt(1 + grade * grade)
    held = time <= release
    drift = np.max(np.abs(out[held, 6])) / sin_a  # distance along the road
    assert drift < 1e-3
    assert np.max(np.abs(out[held & (time > 1.0), 2])) < 1e-5  # true stiction: no creep
    # released in neutral: the car and what turns with the wheels roll back under the grade
    p = VEHICLE.parameters
    mass, r, g = p["vehicle.m"], p["vehicle.r_tire"], 9.80665
    inertia = (p["vehicle.J_wheels"] + mass * r * r + p["I6"] + p["I4"] * p["ia1"] ** 2 + p["I5"] * p["ia2"] ** 2)
    cos_a = 1 / math.sqrt(1 + grade * grade)
    window = (time > release + 1.0) & (time < release + 3.0)
    speed = out[window, 2]
    assert np.all(speed < -0.3)
    measured = np.polyfit(time[window], speed, 1)[0]
    v_mid = float(np.mean(speed))
    aero = 0.5 * p["vehicle.rho_air"] * p["vehicle.c_d"] * p["vehicle.area"] * v_mid * abs(v_mid)
    analytic = -(mass * g * sin_a - p["vehicle.f_roll"] * mass * g * cos_a + aero) * r * r / inertia
    assert measured == pytest.approx(analytic, rel=0.01)


def test_reverse_launch_drives_backwards_with_the_engine_turning_forwards(plant):
    # the clutch follows the engine's torque as it comes (the manifold fills in about 0.3 s at idle)
    time, out = _drive(plant, lambda t: _inputs(throttle=0.3, clutch1=min(120.0, max(120.0 * (t - 0.3), 0.0)),
                                                gear_odd=-1), 4.0)
    assert out[-1, 2] < -1.0
    assert np.min(out[:, 0]) > 600 * RPM


def test_inputs_out_of_range_are_fmi_errors_naming_them(fmu):
    with FmuPlant(fmu(), INPUTS, ["engine_speed"]) as plant:
        plant.start(VEHICLE.parameters)
        with pytest.raises(PlantError, match=r"input 'throttle' = 1.5 is outside \[0, 1\]"):
            plant.step(_inputs(throttle=1.5), 1e-3)
        plant.start(VEHICLE.parameters)
        with pytest.raises(PlantError, match=r"input 'gear_odd' = 7 is outside \[-1, 6\]"):
            plant.step(_inputs(gear_odd=7), 1e-3)


def test_inputs_reach_the_instance_after_every_start_though_the_plant_skips_repeated_ones(fmu):
    # the plant leaves out the set calls for inputs the instance holds already, the Real and the
    # Integer ones each on their own: a start puts other values there, so the same inputs applied
    # after it must be set again
    # (the grade acts on the car's acceleration at once; a steeper one pulls it back harder)
    with FmuPlant(fmu(), INPUTS, ["vehicle_acceleration", "gear_odd_valid"]) as plant:
        plant.start(VEHICLE.parameters, start_inputs={"grade": 0.02})
        gentle, valid = plant.read()
        assert valid == 1.0
        plant.set_inputs(_inputs(grade=0.08, gear_odd=2))  # 2 is no gear of the solid shaft
        steep, valid = plant.read()
        assert steep < gentle - 0.3 and valid == 0.0
        plant.set_inputs(_inputs(grade=0.08, gear_odd=2))  # the same again: nothing to set
        assert list(plant.read()) == [steep, 0.0]
        plant.set_inputs(_inputs(grade=0.05, gear_odd=2))  # a new grade, the same gear
        assert steep < plant.read()[0] < gentle and plant.read()[1] == 0.0
        plant.start(VEHICLE.parameters, start_inputs={"grade": 0.02})
        assert list(plant.read()) == [gentle, 1.0]
        plant.set_inputs(_inputs(grade=0.05, gear_odd=2))
        assert steep < plant.read()[0] < gentle and plant.read()[1] == 0.0


def test_a_gear_input_that_is_no_gear_of_its_shaft_warns_and_selects_neutral(fmu):
    with FmuPlant(fmu(), INPUTS, ["sync_odd_slip_speed", "solid_shaft_speed"]) as plant:
        plant.start(VEHICLE.parameters, start_states=_moving_in_first(20.0))
        for _ in range(200):
            out = plant.step(_inputs(gear_odd=2), 1e-3)
        assert any("input 'gear_odd' = 2 is not accepted" in message and "neutral" in message
                   for message in plant.messages)
        assert out[0] == 0.0  # no synchronizer selected on the solid shaft


def test_a_tie_up_step_is_bounded(fmu):
    with FmuPlant(fmu(), INPUTS, ["engine_speed", "clutch1_torque", "clutch2_torque"]) as plant:
        states = _moving_in_first(30.0)
        states["sync2.dog"] = 1.0
        plant.start(VEHICLE.parameters, start_inputs={"gear_odd": 1, "gear_even": 2}, start_states=states)
        worst = 0.0
        for _ in range(300):
            start = clock.perf_counter()
            plant.step(_inputs(throttle=1.0, clutch1=1e9, clutch2=1e9, gear_odd=1, gear_even=2), 1e-3)
            worst = max(worst, clock.perf_counter() - start)
        assert worst < 0.05
        # both clutches at their actuator limit fight each other, and the engine is dragged down
        out = plant.read()
        assert abs(out[1]) > 100 and abs(out[2]) > 100


# -- clutch heat and friction: DCT.Examples.ClutchHeating ---------------------------------

HEAT_CAPACITIES = {"facing": 40.0, "pressurePlate": 1150.0, "centrePlate": 2070.0, "housing": 7200.0}
NODES = ["facing1", "facing2", "pressurePlate1", "pressurePlate2", "centrePlate", "housing"]


def _capacity(node: str) -> float:
    return HEAT_CAPACITIES[node.rstrip("12")]


def test_one_engagement_raises_the_temperatures_by_its_energy_over_the_heat_capacity(fmu):
    # the housing insulated from ambient, fast conduction inside: all parts end at one temperature
    start = {"housing.G_ambient_0": 0.0, "housing.G_ambient_speed": 0.0, "housing.G_plate_0": 300.0}
    names = [f"housing.{n}.T" for n in NODES]
    result = simulate_fmu(fmu("DCT.Examples.ClutchHeating"), stop_time=400.0, output_interval=0.01,
                          start_values=start, output=["clutch_loss", "heat_stored", "slip_speed", *names])
    energy = result["clutch_loss"][-1]
    j1, j2, w0 = 0.25, 0.75, 200.0
    assert energy == pytest.approx(0.5 * j1 * j2 / (j1 + j2) * w0 * w0, rel=1e-3)  # the inelastic-coupling loss
    rise = energy / sum(_capacity(n) for n in NODES)
    for name in names:
        assert result[name][-1] - 293.15 == pytest.approx(rise, rel=0.01), name
    assert result["heat_stored"][-1] == pytest.approx(energy, rel=1e-4)


def test_cooling_follows_the_network_time_constants(fmu):
    # no slip, parts hot: the linear network C dT/dt = -L (T - T_ambient) from DualClutchHousing's
    # defaults (facings 30 W/K into each plate, plates 2 W/K to the housing, 10 W/K to ambient)
    g_facing, g_plate, g_ambient, ambient = 30.0, 2.0, 10.0, 293.15
    edges = [("facing1", "pressurePlate1", g_facing), ("facing1", "centrePlate", g_facing),
             ("facing2", "pressurePlate2", g_facing), ("facing2", "centrePlate", g_facing),
             ("pressurePlate1", "housing", g_plate), ("pressurePlate2", "housing", g_plate),
             ("centrePlate", "housing", g_plate)]
    index = {n: i for i, n in enumerate(NODES)}
    laplacian = np.zeros((6, 6))
    for a, b, g in edges:
        i, j = index[a], index[b]
        laplacian[i, i] += g
        laplacian[j, j] += g
        laplacian[i, j] -= g
        laplacian[j, i] -= g
    laplacian[index["housing"], index["housing"]] += g_ambient
    system = -np.diag([1 / _capacity(n) for n in NODES]) @ laplacian
    excess0 = np.array([250.0, 40.0, 120.0, 30.0, 180.0, 60.0])
    start = {"w_start": 0.0, "tau_capacity": 0.0}
    start.update({f"housing.{n}.T": ambient + excess0[i] for i, n in enumerate(NODES)})
    names = [f"housing.{n}.T" for n in NODES]
    result = simulate_fmu(fmu("DCT.Examples.ClutchHeating"), stop_time=1200.0, output_interval=1.0,
                          start_values=start, output=names)
    eigenvalues = np.linalg.eigvals(system)
    assert np.all(eigenvalues.real < 0)  # time constants from 1 s (facings) to about 20 min (housing)
    worst = 0.0
    for k, t in enumerate(result["time"]):
        analytic = expm(system * t) @ excess0
        measured = np.array([result[name][k] - ambient for name in names])
        worst = max(worst, np.max(np.abs(measured - analytic)) / np.max(excess0))
    assert worst < 0.02


def test_friction_falls_as_the_clutch_heats_as_its_table_says(fmu):
    # a heavy driving inertia slipping against a driven one held nearly still: constant command
    start = {"J_driving": 1000.0, "J_driven": 1e6, "w_start": 100.0, "tau_capacity": 100.0}
    result = simulate_fmu(fmu("DCT.Examples.ClutchHeating"), stop_time=60.0, output_interval=0.05,
                          start_values=start, output=["clutch_torque", "facing_temperature", "slip_speed"])
    knots_1, knots_2 = _array("clutch1.friction.knots_1"), _array("clutch1.friction.knots_2")
    values = _array("clutch1.friction.values")
    moving = result["time"] > 0.1
    expected = [100.0 * _bilinear(knots_1, knots_2, values, temperature, abs(slip)) / 0.3
                for temperature, slip in zip(result["facing_temperature"][moving], result["slip_speed"][moving],
                                             strict=True)]
    assert np.allclose(result["clutch_torque"][moving], expected, rtol=0.01)
    assert result["facing_temperature"][-1] > 573.15  # past 300 degC
    assert result["clutch_torque"][-1] < 0.85 * result["clutch_torque"][moving][0]


# -- energy account with heat, judder ----------------------------------------------------

def _account_closes(result) -> dict:
    assert result.status == "ok", result.error
    account = compute_metrics(result)["energy_J"]
    assert abs(account["imbalance_ratio"]) < 1e-4, account
    assert abs(account["heat"]["imbalance"]) < 1e-4 * account["throughput"], account
    return account


def test_energy_account_with_heat_closes_over_a_launch_a_tow_and_a_long_creep(fmu):
    with make_plant(fmu()) as plant:
        launch = _account_closes(run(load_scenario(SCENARIO_DIR / "launch.toml"), plant=plant, progress=False))
        tow = load_scenario(SCENARIO_DIR / "uphill_tow_launch.toml")
        tow.grade = [(0.0, 0.12)]
        tow.extra_mass_kg = 1500.0
        towed = _account_closes(run(tow, plant=plant, progress=False))
        creep = load_scenario(SCENARIO_DIR / "creep.toml")
        creep.duration_s = 30.0
        crept = _account_closes(run(creep, plant=plant, progress=False))
    assert towed["heat"]["from_clutches"] > 5 * launch["heat"]["from_clutches"]
    assert crept["heat"]["to_ambient"] > 0


def _late_oscillation(result) -> tuple[float, float, float]:
    """RMS of the output torque's 5-20 Hz content in the middle and the end of the slip phase,
    and the frequency of its largest component."""
    time, torque = result.time, result.signal("output_shaft_torque")
    lock = result.lock_time_s or time[-1]
    slip = (time > 0.3) & (time < lock)
    spectrum = np.abs(np.fft.rfft(torque[slip] - np.polyval(
        np.polyfit(time[slip], torque[slip], 3), time[slip])))
    frequencies = np.fft.rfftfreq(int(slip.sum()), result.scenario.step_s)
    band = (frequencies > 4.0) & (frequencies < 25.0)
    peak = float(frequencies[band][np.argmax(spectrum[band])])

    def rms(a, b):
        window = (time > a) & (time < b)
        detrended = torque[window] - np.polyval(np.polyfit(time[window], torque[window], 2), time[window])
        return float(np.std(detrended))

    return rms(1.2, 1.6), rms(1.6, lock - 0.5), peak  # the lock-up (its last 0.5 s) left out


def test_a_falling_friction_characteristic_makes_the_launch_judder(fmu):
    judder = load_scenario(SCENARIO_DIR / "judder_launch.toml")
    smooth = copy.deepcopy(judder)
    for name in list(smooth.plant_overrides):
        if name.startswith("clutch1.friction.values"):
            del smooth.plant_overrides[name]  # back to the default facing, mu rising with slip
    with make_plant(fmu()) as plant:
        shaking = run(judder, plant=plant, progress=False)
        calm = run(smooth, plant=plant, progress=False)
    middle, late, peak = _late_oscillation(shaking)
    calm_middle, calm_late, _ = _late_oscillation(calm)
    assert 5.0 <= peak <= 20.0  # the driveline's first torsional mode
    assert late >= 0.9 * middle  # self-excited: sustained or growing while the clutch slips
    assert calm_late < 0.6 * calm_middle  # the default facing damps the same mode out
    assert late > 3 * calm_late
