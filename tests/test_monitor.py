"""The run-time monitor (control/monitor.py): each invariant broken on purpose fails the run
with its reason and time; whole runs through the FMU where a calibration or a sabotaged
controller can break it, the monitor alone on made-up measurements where no run could."""

from __future__ import annotations

import pytest

from dct_cosim.contract import Measurements
from dct_cosim.control.monitor import InvariantViolation, Monitor
from dct_cosim.control.schedule import ShiftSchedule
from dct_cosim.control.state import Commands, TcuState
from dct_cosim.control.view import TcuView
from dct_cosim.cosim import master
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

RPM = 3.141592653589793 / 30


@pytest.fixture(scope="module")
def plant(fmu):
    with make_plant(fmu()) as instance:
        yield instance


def _run(plant, name: str, overrides: dict | None = None):
    return run(load_scenario(SCENARIO_DIR / name, overrides), plant=plant, progress=False)


def test_a_good_run_breaks_no_invariant(plant):
    result = _run(plant, "upshift_1_2_short.toml")
    assert result.status == "ok", result.error


def test_a_selected_gear_other_than_the_believed_one_fails_the_run(plant, monkeypatch):
    # the old launch-in-3rd: the controller believes 1st while its odd shaft still selects 3rd
    # (the sabotage wraps the controller block the master makes: a compiled class takes no patch)
    make = master.controller_for

    class Sabotaged:
        def __init__(self, scenario):
            self.block = make(scenario)
            self.tcu = self.block.tcu

        def start(self, driver):
            return self.block.start(driver)

        def step(self, t, m, driver):
            commands = self.block.step(t, m, driver)
            if t > 0.5:  # what the TCU commands, and so what reaches the plant
                self.tcu.state.commands.gear_odd = commands.gear_odd = 3
            return commands

    monkeypatch.setattr(master, "controller_for", Sabotaged)
    result = _run(plant, "launch.toml")
    assert result.status == "failed"
    assert result.error.startswith("gear: at t=") and "believes gear 1 on the odd shaft" in result.error
    assert "selects gear 3" in result.error
    assert len(result.time) > 400  # what was computed up to the violation is kept


def test_a_shaft_that_does_not_turn_at_the_believed_gears_ratio_fails_the_run(plant):
    # the TCU's ratio of 2nd is wrong: it believes 2nd engaged, the shaft turns at the real one's
    scenario = load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml")
    scenario.calibration.gear_ratios[2] = 3.2
    result = run(scenario, plant=plant, progress=False)
    assert result.status == "failed" and result.error.startswith("gear: ") and "it would turn at" in result.error


def test_clutch_heat_past_the_calibrations_limits_fails_the_run(plant):
    hot = _run(plant, "launch.toml", {"calibration.limits.facing_temperature_C": 50.0})
    assert hot.status == "failed" and hot.error.startswith("clutch heat: ") and "limit 50 degC" in hot.error
    energy = _run(plant, "launch.toml", {"calibration.limits.engagement_energy_kJ": 2.0})
    assert energy.status == "failed" and "kJ of slip energy in one engagement" in energy.error


def test_a_shift_past_its_time_limit_fails_the_run_while_it_is_under_way(plant):
    result = _run(plant, "upshift_1_2_short.toml", {"calibration.shift.time_limit_s": 0.2})
    assert result.status == "failed" and result.error.startswith("shift time: shift 1-2")
    assert "has not completed" in result.error
    assert result.time[-1] < 2.0  # stopped at the violation, not at the end


# -- invariants no run of the bundled controller can break: the monitor on made-up states --------

def _monitor(**limits) -> Monitor:
    calibration = load_scenario(SCENARIO_DIR / "launch.toml").calibration
    for name, value in limits.items():
        setattr(calibration.limits, name, value)
    return Monitor(calibration, rev_limit=712.1)


def _state(**values) -> Measurements:
    """Measurements of a car stopped with both clutches open, overridden by `values`."""
    m = {name: 0.0 for name in (
        "engine_speed", "solid_shaft_speed", "hollow_shaft_speed", "output_shaft_speed", "clutch1_slip_speed",
        "clutch2_slip_speed", "clutch1_loss", "clutch2_loss", "clutch1_torque", "clutch2_torque", "engine_work",
        "sync_loss", "gearbox_loss", "damper_loss", "road_loss", "brake_loss", "heat_to_ambient", "stored_energy",
        "heat_stored")}
    m.update(clutch1_temperature=300.0, clutch2_temperature=300.0, engine_speed=83.8)
    m.update(values)
    return Measurements(**m)


def _tcu(gear_odd: int = 1, clutch1: float = 0.0, believed: int = 1) -> TcuView:
    """What the monitor reads of a TCU: the view of a hand-made state record, in gear `believed`
    on the odd shaft with 2nd on the even one, its last commands `clutch1` and the odd shaft's
    selection `gear_odd`; no TCU, no plant."""
    calibration = load_scenario(SCENARIO_DIR / "launch.toml").calibration
    state = TcuState(calibration, 0.001, start_gear=believed, start_phase="drive", idle_gear=2)
    state.commands = Commands(clutch1=clutch1, gear_odd=gear_odd, gear_even=2)
    return TcuView(calibration, 0.001, "drive", ShiftSchedule(calibration, True, None), state)


def test_a_drive_off_in_third_fails_unless_the_scenario_asks_for_it():
    state = _state(clutch1_slip_speed=60.0, engine_speed=110.0, solid_shaft_speed=20.0, output_shaft_speed=3.35)
    tcu = _tcu(gear_odd=3, clutch1=80.0, believed=3)
    with pytest.raises(InvariantViolation, match=r"launch gear: at t=1.000 s the odd clutch slips .* in gear 3"):
        _monitor().check(1.0, tcu, state)
    asked = Monitor(load_scenario(SCENARIO_DIR / "launch.toml").calibration, launch_gears=(1, 2, -1, 3))
    asked.check(1.0, tcu, state)  # a scenario that starts the car in 3rd asks for it


def test_opposite_clutch_torques_beyond_the_tie_up_limit_fail():
    tcu = _tcu()
    _monitor().check(1.0, tcu, _state(clutch1_torque=30.0, clutch2_torque=15.0))  # same sign: no tie-up
    with pytest.raises(InvariantViolation, match=r"tie-up: at t=1.000 s .* \(30 and -25 N.m; limit 20 N.m\)"):
        _monitor().check(1.0, tcu, _state(clutch1_torque=30.0, clutch2_torque=-25.0))


def test_an_engine_driven_past_its_rev_limiter_fails():
    with pytest.raises(InvariantViolation, match=r"over-rev: at t=1.000 s the engine turns at 7100 rpm"):
        _monitor().check(1.0, _tcu(), _state(engine_speed=7100 * RPM))


def test_an_open_energy_account_fails():
    monitor = _monitor()
    monitor.check_energy(0.0, _state())
    monitor.check_energy(1.0, _state(engine_work=1000.0, road_loss=600.0, stored_energy=399.95))  # 5e-5: closes
    with pytest.raises(InvariantViolation, match=r"energy: at t=2.000 s the plant's energy account is open by 10"):
        monitor.check_energy(2.0, _state(engine_work=1000.0, road_loss=600.0, stored_energy=390.0))


def test_a_locked_clutch_that_lugs_the_engine_fails_after_the_lug_time():
    monitor = _monitor()
    lugged = dict(engine_speed=550 * RPM, solid_shaft_speed=550 * RPM, output_shaft_speed=550 * RPM / 15.0)
    tcu = _tcu(clutch1=150.0)
    monitor.ratios[1] = 15.0  # (the shaft turns at the believed gear's ratio)
    monitor.check(1.0, tcu, _state(**lugged))
    monitor.check(1.05, tcu, _state(**lugged))  # within the lug time
    # slipping with the engine the slower, the clutch pulls it up: not lugged, the timer restarts
    monitor.check(1.08, tcu, _state(**lugged, clutch1_slip_speed=-20.0))
    monitor.check(1.1, tcu, _state(**lugged))
    with pytest.raises(InvariantViolation, match=r"lugging: at t=1.250 s a clutch has held the engine down at 550 "
                                                 r"rpm since t=1.100 s \(lug speed 650 rpm for at most 0.1 s\)"):
        monitor.check(1.25, tcu, _state(**lugged))
    _monitor().check(2.0, _tcu(), _state(engine_speed=500 * RPM))  # the clutches open: the engine idles low, no lug


def test_a_slipping_clutch_that_drags_the_engine_down_below_the_lug_speed_fails_too():
    # a braked stop that declutches too late: the clutch slips, the engine the faster, and still
    # pulls it down with the car
    monitor = _monitor()
    monitor.ratios[1] = 15.0
    dragged = dict(engine_speed=560 * RPM, solid_shaft_speed=540 * RPM, output_shaft_speed=540 * RPM / 15.0,
                   clutch1_slip_speed=20 * RPM)
    tcu = _tcu(clutch1=60.0)
    monitor.check(3.0, tcu, _state(**dragged))
    with pytest.raises(InvariantViolation, match=r"lugging: at t=3.150 s a clutch has held the engine down at 560 rpm"):
        monitor.check(3.15, tcu, _state(**dragged))
