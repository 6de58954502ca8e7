"""Driveability events and features (driveability.py) against signals with a known answer, the
rating model's transfer functions and file, and the events of real runs: those the controller
logged, and the same grades from a run and from its own time series read back as a log."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from dct_cosim.analysis.driveability import (
    ArraySignals,
    Event,
    driveability,
    event_features,
    find_events,
    kick,
    response_delay,
    shifts_from_gear,
    shuffle,
    torque_hole,
)
from dct_cosim.analysis.rating import NO_RATING, RatingModel, TransferFunction, load_rating_model, rate_events
from dct_cosim.files import ScenarioError

DT = 1e-3


def _time(seconds: float) -> np.ndarray:
    return np.arange(int(round(seconds / DT)) + 1) * DT


def test_the_response_delay_is_the_time_to_the_first_change_of_a_tenth_of_a_metre_per_second_squared():
    t = _time(2.0)
    ramp = np.clip((t - 0.3) * 2.0, 0.0, 1.5)  # 2 m/s3 from 0.3 s on
    start = int(0.1 / DT)
    assert response_delay(t, ramp, start) == pytest.approx(0.2 + 0.05, abs=2 * DT)
    assert response_delay(t, -ramp, start, rising=False) == pytest.approx(0.25, abs=2 * DT)
    assert response_delay(t, np.zeros_like(t), start) is None  # nothing happens: no delay to give


def test_the_kick_is_the_overshoot_above_what_the_acceleration_settles_to():
    t = _time(2.0)
    step_response = 1.0 + 0.4 * np.exp(-3.0 * t) * np.sin(2 * math.pi * 2.0 * t)
    peak = float(np.max(step_response))
    assert kick(step_response, 1.0) == pytest.approx(peak - 1.0, abs=1e-12)
    assert kick(np.full_like(t, 1.0), 1.0) == 0.0
    assert kick(-step_response, -1.0, rising=False) == pytest.approx(peak - 1.0, abs=1e-12)


def test_the_torque_hole_is_the_dip_below_the_acceleration_before_and_its_width_at_half_depth():
    t = _time(1.0)
    # a dip of 0.8 m/s2 from 2.0, a half-sine 0.4 s long: below half its depth for a third of it (2/3 of 0.4 s)
    dip = np.where((t > 0.3) & (t < 0.7), 0.8 * np.sin(math.pi * (t - 0.3) / 0.4), 0.0)
    depth, width = torque_hole(t, 2.0 - dip, 2.0)
    assert depth == pytest.approx(0.8, rel=1e-4)
    assert width == pytest.approx(0.4 * 2 / 3, abs=3 * DT)
    assert torque_hole(t, np.full_like(t, 2.5), 2.0) == (0.0, 0.0)  # no dip


def test_shuffle_is_the_first_swing_of_a_damped_oscillation_and_its_decay_per_period():
    t = _time(3.0)
    frequency, damping = 3.0, 1.5  # Hz, 1/s
    oscillation = 1.2 + 0.5 * np.exp(-damping * t) * np.cos(2 * math.pi * frequency * t)
    swing, decay = shuffle(oscillation, 1.2)
    # first swing: between its first two turning points, the trough about half a period on and the
    # next crest (x' = 0 where omega t = n pi - atan(damping / omega))
    omega = 2 * math.pi * frequency

    def turning(n: int) -> float:
        t_n = (n * math.pi - math.atan(damping / omega)) / omega
        return 0.5 * math.exp(-damping * t_n) * math.cos(omega * t_n)

    assert swing == pytest.approx(turning(2) - turning(1), rel=1e-3)
    assert decay == pytest.approx(math.exp(-damping / frequency), rel=2e-2)  # one period on
    assert shuffle(np.full_like(t, 1.2), 1.2) == (0.0, 0.0)


def test_peak_and_rms_jerk_and_the_vdv_of_a_ramp_are_the_ramps():
    t = _time(2.0)
    acceleration = np.clip(t - 0.5, 0.0, 1.0) * 3.0  # 3 m/s3 for 1 s
    event = Event("tip_in", "tip_in", 0.25, 1.75)
    features = event_features(event, t, acceleration, DT)
    assert features["peak_jerk_mps3"] == pytest.approx(3.0, rel=1e-3)
    inside = 1.0 / 1.5  # the ramp's share of the window
    assert features["rms_jerk_mps3"] == pytest.approx(3.0 * math.sqrt(inside), rel=1e-2)
    # VDV of a(t) - a(start): 1 s ramp to 3 (integral of (3x)^4 over 0..1 = 81/5) then 3 for 0.25 s
    assert features["vdv"] == pytest.approx((81 / 5 + 81 * 0.25) ** 0.25, rel=1e-2)
    assert features["response_delay_s"] == pytest.approx(0.25 + 0.1 / 3.0, abs=2 * DT)


def _log(seconds: float, pedal, speed, brake=None, acceleration=None) -> tuple[np.ndarray, ArraySignals]:
    t = _time(seconds)
    values = {"throttle": pedal(t), "vehicle_speed": speed(t),
              "brake_torque": brake(t) if brake else np.zeros_like(t),
              "vehicle_acceleration": acceleration(t) if acceleration else np.gradient(speed(t), DT)}
    return t, ArraySignals(DT, values)


def test_events_found_in_a_made_up_drive():
    t, signals, _ = _made_up_drive()
    kinds = [(e.kind, round(e.start_s, 1)) for e in find_events(t, signals, [])]
    assert kinds == [("launch", 1.0), ("tip_in", 6.0), ("tip_out", 9.0), ("stop", 14.0), ("creep", 16.0)]
    shifted = find_events(t, signals, [{"from_gear": 2, "to_gear": 3, "start_s": 5.9, "end_s": 6.8,
                                        "kind": "power_on_upshift", "reason": "schedule"}])
    assert [(e.kind, e.event_class) for e in shifted][1] == ("shift", "power_on_upshift")
    assert "tip_in" not in [e.kind for e in shifted]  # inside a shift, the shift is the event


def test_shifts_read_from_an_engaged_gear_signal():
    t = _time(4.0)
    gear = np.select([t < 1.0, t < 2.0, t < 3.0], [1, 2, 3], 2)
    pedal = np.where(t < 2.5, 0.4, 0.0)
    shifts = shifts_from_gear(t, gear, pedal)
    assert [(s["from_gear"], s["to_gear"], s["kind"]) for s in shifts] == [
        (1, 2, "power_on_upshift"), (2, 3, "power_on_upshift"), (3, 2, "power_off_downshift")]
    assert shifts[0]["end_s"] == pytest.approx(1.0, abs=DT)


def test_a_transfer_function_grades_between_its_points_and_the_lowest_feature_limits_the_event():
    jerk = TransferFunction((5.0, 20.0), (9.0, 3.0))
    assert jerk.grade(5.0) == 9.0 and jerk.grade(12.5) == pytest.approx(6.0) and jerk.grade(100.0) == 3.0
    model = RatingModel({"power_on_upshift": {"peak_jerk_mps3": jerk,
                                              "duration_s": TransferFunction((0.5, 1.5), (9.0, 4.0))}}, "a jury")
    events = [Event("shift", "power_on_upshift", 1.0, 2.0, features={"peak_jerk_mps3": 8.0, "duration_s": 1.3}),
              Event("shift", "power_on_upshift", 5.0, 6.0, features={"peak_jerk_mps3": 17.0, "duration_s": 0.6}),
              Event("launch", "launch", 0.0, 1.0, features={"peak_jerk_mps3": 3.0})]
    report = rate_events(events, model)
    assert events[0].grade == pytest.approx(5.0) and events[0].limited_by == "duration_s"
    assert events[1].grade == pytest.approx(4.2) and events[1].limited_by == "peak_jerk_mps3"
    assert events[2].grade is None  # a class the model does not cover stays unrated
    upshifts = report["classes"]["power_on_upshift"]
    assert upshifts["worst"] == pytest.approx(4.2) and upshifts["mean"] == pytest.approx(4.6)
    assert upshifts["worst_start_s"] == 5.0 and report["classes"]["launch"]["rated"] == 0
    assert rate_events([Event("launch", "launch", 0.0, 1.0)], NO_RATING)["classes"]["launch"]["worst"] is None


def test_a_rating_file_is_read_and_a_bad_one_names_the_key(tmp_path):
    good = tmp_path / "jury.toml"
    good.write_text('source = "our jury, 2026"\n[events.launch.peak_jerk_mps3]\npoints = [[2.0, 9.0], [12.0, 4.0]]\n')
    model = load_rating_model(good)
    assert model.source == "our jury, 2026"
    assert model.classes["launch"]["peak_jerk_mps3"].grade(7.0) == pytest.approx(6.5)
    bad = tmp_path / "bad.toml"
    bad.write_text('source = "x"\n[events.launch.peak_jerk_mps3]\npoints = [[2.0, 9.0], [12.0, 14.0]]\n')
    with pytest.raises(ScenarioError, match=r"bad.toml: key 'events.launch.peak_jerk_mps3.points'.*grades in 1..10"):
        load_rating_model(bad)
    decreasing = tmp_path / "decreasing.toml"
    decreasing.write_text('source = "x"\n[events.launch.peak_jerk_mps3]\npoints = [[12.0, 9.0], [2.0, 4.0]]\n')
    with pytest.raises(ScenarioError, match=r"decreasing.toml: key 'events.launch.peak_jerk_mps3.points'"):
        load_rating_model(decreasing)
    misspelt = tmp_path / "misspelt.toml"  # a feature no event has would never grade anything: said
    misspelt.write_text('source = "x"\n[events.launch.peak_jerk]\npoints = [[2.0, 9.0], [12.0, 4.0]]\n')
    with pytest.raises(ScenarioError, match=r"misspelt.toml: key 'events.launch.peak_jerk': expected a feature"):
        load_rating_model(misspelt)
    misspelt.write_text('source = "x"\n[events.lanch.kick_mps2]\npoints = [[0.0, 9.0], [1.0, 4.0]]\n')
    with pytest.raises(ScenarioError, match=r"misspelt.toml: key 'events.lanch': expected an event class"):
        load_rating_model(misspelt)


def _made_up_drive() -> tuple[np.ndarray, ArraySignals, list[dict]]:
    """Standing, a launch at 1 s, a logged 1-2 at 3 s (20 km/h at 4.6 s), a tip-in at 6 s, a
    tip-out at 9 s, braking to a stop at 12-15 s, creeping off both pedals from 16 s."""
    def pedal(t):
        return np.select([t < 1.0, t < 6.0, t < 6.3, t < 9.0, t < 9.3, t < 12.0],
                         [0.0, 0.3, 0.3 + (t - 6.0) * 1.0, 0.6, 0.6 - (t - 9.0) * 2.0, 0.0], 0.0)

    def speed(t):
        rise = np.clip(t - 1.0, 0.0, 11.0) * 1.2
        fall = np.clip(t - 12.0, 0.0, 3.0) / 3.0 * 13.2
        creep = np.clip(t - 16.0, 0.0, 0.5) * 2.0  # 1 m/s from 16.5 s on
        return np.maximum(rise - fall, 0.0) * (t < 15.0) + creep

    def brake(t):
        return np.where((t > 12.0) & (t < 16.0), 800.0, 0.0)

    t, signals = _log(19.0, pedal, speed, brake)
    shifts = [{"from_gear": 1, "to_gear": 2, "start_s": 3.0, "end_s": 3.8, "kind": "power_on_upshift",
               "reason": "schedule", "engine_flare_rpm": 12.0, "tie_up_Nm": 3.5}]
    return t, signals, shifts


def test_every_event_of_a_made_up_drive_has_its_window_its_details_and_its_features():
    t, signals, shifts = _made_up_drive()
    report = driveability(t, signals, shifts)
    events = {(e["kind"], round(e["start_s"], 1)): e for e in report["events"]}
    assert list(events) == [("launch", 1.0), ("shift", 3.0), ("tip_in", 6.0), ("tip_out", 9.0), ("stop", 14.0),
                            ("creep", 16.0)]
    launch, shift = events[("launch", 1.0)], events[("shift", 3.0)]
    assert launch["end_s"] == pytest.approx(3.0)  # up to its first shift (20 km/h comes later)
    assert set(launch["features"]) == {"peak_jerk_mps3", "rms_jerk_mps3", "vdv", "duration_s", "response_delay_s",
                                       "kick_mps2", "shuffle_mps2", "shuffle_decay"}
    assert launch["features"]["duration_s"] == pytest.approx(2.0)
    assert shift["class"] == "power_on_upshift" and shift["end_s"] == pytest.approx(3.8 + 0.3)
    assert (shift["from_gear"], shift["to_gear"], shift["reason"], shift["shift_type"], shift["skip"]) == (
        1, 2, "schedule", "power_on_upshift", False)
    assert shift["features"]["duration_s"] == pytest.approx(0.8)  # the shift's own end, not the tail's
    assert shift["features"]["engine_flare_rpm"] == 12.0 and shift["features"]["tie_up_Nm"] == 3.5
    assert {"torque_hole_mps2", "torque_hole_s", "shuffle_mps2"} <= set(shift["features"])
    assert "response_delay_s" not in shift["features"]
    tip_in, tip_out = events[("tip_in", 6.0)], events[("tip_out", 9.0)]
    assert tip_in["end_s"] == pytest.approx(7.5) and tip_out["end_s"] == pytest.approx(10.5)
    stop, creep = events[("stop", 14.0)], events[("creep", 16.0)]
    # the stop: a second before the car stands (at 14.98 s, 0.3 km/h) to half a second after
    assert stop["end_s"] - stop["start_s"] == pytest.approx(1.5) and stop["end_s"] == pytest.approx(15.48, abs=0.01)
    assert set(stop["features"]) == {
        "peak_jerk_mps3", "rms_jerk_mps3", "vdv", "duration_s"}
    assert creep["end_s"] == pytest.approx(19.0) and creep["class"] == "creep"
    assert [e["braking"] for e in events.values()] == [False, False, False, False, True, False]
    assert all(e["grade"] is None and e["limited_by"] is None for e in events.values())
    assert report["model"] == NO_RATING.source
    assert {name: c["count"] for name, c in report["classes"].items()} == {
        "launch": 1, "power_on_upshift": 1, "tip_in": 1, "tip_out": 1, "stop": 1, "creep": 1}


def test_a_trace_read_as_a_log_gives_the_events_of_its_signals_and_its_gear_gives_the_shifts():
    from dct_cosim.analysis.driveability import trace_driveability

    t, signals, shifts = _made_up_drive()
    values = {name: signals.signal(name) for name in ("throttle", "vehicle_speed", "brake_torque")}
    direct = driveability(t, signals, shifts)
    traced = trace_driveability(t, values, shifts=shifts)  # the acceleration from the speed's gradient
    assert [(e["kind"], pytest.approx(e["start_s"], abs=1e-9), pytest.approx(e["end_s"], abs=1e-9))
            for e in direct["events"]] == [(e["kind"], e["start_s"], e["end_s"]) for e in traced["events"]]
    # a log without the brake has none; one on its own time base is put on one step
    coarse = {name: v[::10] for name, v in values.items() if name != "brake_torque"}
    resampled = trace_driveability(t[::10], coarse)
    assert [e["kind"] for e in resampled["events"]] == ["launch", "tip_in", "tip_out", "stop", "creep"]
    assert not any(e["braking"] for e in resampled["events"])
    # the engaged gear (selections and capacities) gives the shifts where none are logged
    geared = dict(values, gear_odd=np.where(t < 3.6, 1.0, 3.0), gear_even=np.full_like(t, 2.0),
                  clutch1_capacity=np.where(t < 3.6, 200.0, 0.0), clutch2_capacity=np.where(t < 3.6, 0.0, 200.0))
    found = [e for e in trace_driveability(t, geared)["events"] if e["kind"] == "shift"]
    assert [(e["from_gear"], e["to_gear"], e["class"], round(e["start_s"], 3)) for e in found] == [
        (1, 2, "power_on_upshift", 3.0)]
    with pytest.raises(KeyError, match="the log has no throttle: driveability events need the pedal"):
        trace_driveability(t, {"vehicle_speed": values["vehicle_speed"]})


def test_a_shift_is_rated_as_a_kick_down_a_change_of_mind_or_by_its_power_type():
    from dct_cosim.analysis.driveability import shift_class

    assert shift_class({"kind": "power_on_downshift", "reason": "kick-down"}) == "kick_down"
    assert shift_class({"kind": "power_on_upshift", "reason": "change of mind"}) == "change_of_mind"
    assert shift_class({"kind": "power_off_upshift", "reason": "schedule", "turned": True}) == "change_of_mind"
    assert shift_class({"kind": "power_off_upshift", "reason": "schedule", "turned": False}) == "power_off_upshift"
    assert shift_class({"kind": "power_on_downshift"}) == "power_on_downshift"


def test_shifts_read_from_the_gear_skip_neutral_and_reverse_and_are_typed_by_the_pedal():
    t = _time(5.0)
    gear = np.select([t < 1.0, t < 2.0, t < 3.0, t < 4.0], [-1, 0, 1, 3], 2)
    pedal = np.where(t < 3.5, 0.05, 0.06)  # at PEDAL_PRESSED: not pressed
    shifts = shifts_from_gear(t, gear, pedal, shift_s=0.4)
    assert shifts == [{"from_gear": 1, "to_gear": 3, "start_s": pytest.approx(3.0 - 0.4), "end_s": pytest.approx(3.0),
                       "kind": "power_off_upshift", "reason": "", "completed": True},
                      {"from_gear": 3, "to_gear": 2, "start_s": pytest.approx(3.6), "end_s": pytest.approx(4.0),
                       "kind": "power_on_downshift", "reason": "", "completed": True}]


def test_what_is_no_event():
    # a launch is from standstill, a tip-in is in gear and moving, a stop from at least 3 km/h, a
    # creep lasts a second; a shift not finished is not an event; a tip-in inside a shift is the shift
    t = _time(12.0)
    rolling = np.full_like(t, 1.0)  # 3.6 km/h: not standing, too slow for a tip-in
    pedal = np.where(t < 0.5, 0.0, 0.4)  # off the pedal for less than a creep's second
    _, signals = _log(12.0, lambda t: pedal, lambda t: rolling)
    assert [e.kind for e in find_events(t, signals, [{"start_s": 2.0, "end_s": None, "kind": "x"}])] == []
    creeping = np.where(t < 5.0, 0.5, 0.0)  # 1.8 km/h, then standing: no stop; creep of 5 s off the pedals
    _, signals = _log(12.0, lambda t: np.zeros_like(t), lambda t: creeping)
    assert [(e.kind, e.start_s) for e in find_events(t, signals, [])] == [("creep", 0.0)]
    short = np.where((t > 2.0) & (t < 2.9), 0.7, 0.0)  # rolling 0.9 s at 2.5 km/h: no creep, no stop
    _, signals = _log(12.0, lambda t: np.zeros_like(t), lambda t: short)
    assert find_events(t, signals, []) == []
    fast = np.full_like(t, 10.0)
    dither = np.where(((t > 2.0) & (t < 2.3)) | ((t > 3.0) & (t < 3.3)), 0.5, 0.2)  # two tip-ins 1 s apart
    _, signals = _log(12.0, lambda t: dither, lambda t: fast)
    tip_ins = [e.start_s for e in find_events(t, signals, []) if e.kind == "tip_in"]
    assert tip_ins == [pytest.approx(2.0, abs=DT)]  # the second comes within the first's 1.5 s
    inside = [{"from_gear": 3, "to_gear": 4, "start_s": 1.5, "end_s": 3.5, "kind": "power_on_upshift"}]
    assert [e.kind for e in find_events(t, signals, inside) if e.kind != "tip_out"] == ["shift"]


def test_an_event_class_a_model_lacks_is_graded_by_its_kind_and_grades_stay_in_one_to_ten():
    model = RatingModel({"shift": {"peak_jerk_mps3": TransferFunction((0.0, 10.0), (12.0, -3.0))}})
    upshift = Event("shift", "power_on_upshift", 0.0, 1.0, features={"peak_jerk_mps3": 0.0, "vdv": 1.0})
    model.rate(upshift)
    assert upshift.grade == 10.0 and upshift.limited_by == "peak_jerk_mps3"  # clipped to 10
    harsh = Event("shift", "kick_down", 0.0, 1.0, features={"peak_jerk_mps3": 30.0})
    model.rate(harsh)
    assert harsh.grade == 1.0
    unmeasured = Event("shift", "kick_down", 0.0, 1.0, features={"vdv": 1.0})
    model.rate(unmeasured)
    assert unmeasured.grade is None and unmeasured.limited_by is None
    events = [Event("launch", "launch", float(k), k + 1.0, features={"kick_mps2": kick_value})
              for k, kick_value in enumerate((0.1, 0.5, 0.3))]
    summary = rate_events(events, RatingModel({"launch": {"kick_mps2": TransferFunction((0.0, 1.0), (10.0, 0.0))}},
                                              "a jury"))
    launch = summary["classes"]["launch"]
    assert [e.grade for e in events] == [9.0, 5.0, 7.0]
    assert (launch["count"], launch["rated"], launch["worst"], launch["worst_start_s"], launch["limited_by"]) == (
        3, 3, 5.0, 1.0, "kick_mps2")
    assert launch["mean"] == pytest.approx(7.0) and summary["model"] == "a jury"


def test_a_rating_file_gives_each_feature_its_source_and_refuses_what_it_does_not_know(tmp_path):
    path = tmp_path / "jury.toml"
    path.write_text('source = "our jury"\n[events.kick_down.peak_jerk_mps3]\npoints = [[2.0, 9.0], [12.0, 4.0]]\n'
                    'source = "a study"\n[events.kick_down.duration_s]\npoints = [[0.5, 9.0], [2.0, 3.0]]\n')
    model = load_rating_model(path)
    functions = model.classes["kick_down"]
    assert functions["peak_jerk_mps3"].source == "a study" and functions["duration_s"].source == "our jury"
    assert functions["duration_s"].values == (0.5, 2.0) and functions["duration_s"].grades == (9.0, 3.0)
    for text, message in (
            ('[events.launch.kick_mps2]\npoints = [[0.0, 9.0], [1.0, 4.0]]\n', "key 'source'"),
            ('source = "x"\n', "key 'events'"),
            ('source = "x"\nother = 1\n[events.launch.kick_mps2]\npoints = [[0.0, 9.0], [1.0, 4.0]]\n',
             "unknown key 'other'"),
            ('source = "x"\n[events.launch.kick_mps2]\npoints = [[0.0, 9.0], [1.0, 4.0]]\nweight = 2\n',
             "unknown key 'events.launch.kick_mps2.weight'"),
            ('source = "x"\n[events.launch.kick_mps2]\npoints = [[0.0, 9.0]]\n', "at least two"),
            ('source = "x"\n[events.launch.kick_mps2]\npoints = [[0.0, 0.5], [1.0, 4.0]]\n', "grades in 1..10"),
            ('source = "x"\n[events]\nlaunch = 3\n', "key 'events.launch': expected a table"),
    ):
        path.write_text(text)
        with pytest.raises(ScenarioError, match=re.escape(message)):
            load_rating_model(path)


def test_array_signals_give_floats_and_name_what_they_lack():
    signals = ArraySignals(0.01, {"throttle": np.array([0, 1]), "vehicle_speed": [1.0, 2.0]})
    assert signals.signal("throttle").dtype == float and signals.signal("vehicle_speed").tolist() == [1.0, 2.0]
    with pytest.raises(KeyError, match="the signals have no 'brake_torque' \\(they have throttle, vehicle_speed\\)"):
        signals.signal("brake_torque")


def test_a_run_too_long_to_rate_says_so_and_a_short_one_is_rated_from_its_own_log():
    from dct_cosim.analysis.driveability import MAX_SAMPLES, run_driveability

    class Long:
        times = range(MAX_SAMPLES + 1)

    skipped = run_driveability(Long())
    assert skipped["events"] == [] and skipped["skipped"].startswith(f"{MAX_SAMPLES + 1} samples kept: more than")
    t, signals, shifts = _made_up_drive()

    class Short:
        times, time, sample_s = t, t, signals.sample_s
        signal = staticmethod(signals.signal)

    Short.shifts = shifts
    assert run_driveability(Short()) == driveability(t, signals, shifts)


def test_an_event_as_metrics_json_holds_it():
    event = Event("shift", "kick_down", 1.0, 2.0, {"from_gear": 4, "to_gear": 2}, {"vdv": 0.5}, 6.5, "vdv")
    assert event.record() == {"kind": "shift", "class": "kick_down", "start_s": 1.0, "end_s": 2.0, "from_gear": 4,
                              "to_gear": 2, "features": {"vdv": 0.5}, "grade": 6.5, "limited_by": "vdv"}


@pytest.fixture(scope="module")
def upshift(fmu):
    from dct_cosim.cosim.master import make_plant, run
    from dct_cosim.inputs.scenario import load_scenario
    from dct_cosim.resources import SCENARIO_DIR

    with make_plant(fmu()) as plant:
        return run(load_scenario(SCENARIO_DIR / "upshift_1_2.toml"), plant=plant, progress=False)


def test_the_papers_upshift_has_its_launch_and_its_logged_shift_as_events(upshift):
    report = driveability(upshift.time, upshift, upshift.shifts)
    assert [(e["kind"], e["class"]) for e in report["events"]] == [("launch", "launch"),
                                                                     ("shift", "power_on_upshift")]
    shift = report["events"][1]
    assert shift["start_s"] == upshift.shifts[0]["start_s"]
    assert shift["features"]["duration_s"] == pytest.approx(upshift.shifts[0]["end_s"] - upshift.shifts[0]["start_s"])
    assert 0.0 < shift["features"]["torque_hole_mps2"] < 2.0


def test_a_run_and_its_own_time_series_read_as_a_log_give_the_same_features_and_grades(upshift):
    model = RatingModel({"power_on_upshift": {"peak_jerk_mps3": TransferFunction((4.0, 20.0), (9.0, 2.0))},
                         "launch": {"kick_mps2": TransferFunction((0.0, 1.0), (10.0, 4.0))}}, "a test")
    from_run = driveability(upshift.time, upshift, upshift.shifts, model)
    names = ("throttle", "vehicle_speed", "brake_torque", "vehicle_acceleration", "gear_odd", "gear_even")
    log = ArraySignals(upshift.sample_s, {name: upshift.signal(name).copy() for name in names})
    from dct_cosim.analysis.filters import engaged_gear

    gear = engaged_gear(upshift.signal)
    logged = shifts_from_gear(upshift.time, gear, log.signal("throttle"))
    assert [(s["from_gear"], s["to_gear"]) for s in logged] == [(1, 2)]
    # the log's shift, timed as the controller logged it (a measured log has its own shift times)
    from_log = driveability(upshift.time, log, [dict(logged[0], start_s=upshift.shifts[0]["start_s"],
                                                     end_s=upshift.shifts[0]["end_s"])], model)
    grades = [(e["class"], e["grade"], e["limited_by"]) for e in from_run["events"]]
    assert grades == [(e["class"], e["grade"], e["limited_by"]) for e in from_log["events"]]
    assert all(g is not None for _, g, _ in grades)


def test_compare_finds_the_same_events_and_grades_in_a_run_and_in_its_logs(tmp_path, capsys, fmu):
    # the user's way: a run written with its CSV and MDF4 logs, then `dct-cosim compare --driveability`
    # of the result against each log: both sides found by the same code, with the same grades
    import json

    from dct_cosim.cli import main

    fmu()
    rating = tmp_path / "jury.toml"
    rating.write_text('source = "a test"\n'
                      '[events.power_on_upshift.peak_jerk_mps3]\npoints = [[4.0, 9.0], [20.0, 2.0]]\n'
                      '[events.launch.kick_mps2]\npoints = [[0.0, 10.0], [1.0, 4.0]]\n')
    out = tmp_path / "run"
    assert main(["run", "upshift_1_2", "--out", str(out), "--quiet", "--no-plots", "--format", "csv,npz,mf4",
                 "--rating", str(rating)]) == 0
    run_events = json.loads((out / "metrics.json").read_text())["driveability"]["events"]
    assert [e["class"] for e in run_events] == ["launch", "power_on_upshift"]
    capsys.readouterr()
    for log in ("timeseries.csv", "timeseries.mf4"):
        main(["compare", str(out), str(out / log), "--driveability", "--rating", str(rating)])
        sides = list(json.loads(capsys.readouterr().out)["driveability"].values())
        assert len(sides) == 2
        graded = [[(e["class"], e["grade"], e["limited_by"]) for e in side["events"]] for side in sides]
        assert graded[0] == graded[1], log
        assert [c for c, _, _ in graded[0]] == ["launch", "power_on_upshift"]
        assert all(grade is not None for _, grade, _ in graded[0])
