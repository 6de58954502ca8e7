"""The signal processing under every metric, without a run: the low-pass filter's gain against its
design, read in parts as it is whole, the VDV of signals with a known integral, the engaged gear."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dct_cosim.analysis import filters
from dct_cosim.analysis.filters import (
    Scratch,
    engaged_gear,
    lowpass,
    lowpass_parts,
    parts,
    recursion,
    vibration_dose_value,
)


def test_parts_cover_the_samples_in_order_without_overlap(monkeypatch):
    monkeypatch.setattr(filters, "METRIC_ROWS", 4)
    assert list(parts(3, 13)) == [(3, 7), (7, 11), (11, 13)]
    assert list(parts(0, 4)) == [(0, 4)] and list(parts(5, 5)) == []


def test_the_recursion_from_a_carried_value_is_the_loop_however_it_is_cut(monkeypatch):
    x = np.random.default_rng(3).normal(size=50)
    alpha, initial = 0.3, 2.0
    expected, y = [], initial
    for v in x:
        y = y + alpha * (v - y)
        expected.append(y)
    assert np.array_equal(recursion(x, alpha, initial), expected)
    monkeypatch.setattr(filters, "FILTER_BLOCK", 7)  # blocks of 7: the last y carried over each time
    assert np.array_equal(recursion(x, alpha, initial), expected)
    assert recursion(x, alpha, None)[0] == x[0]  # without one, from the first sample


@pytest.mark.parametrize("frequency_hz", [1.0, 10.0, 40.0])
def test_the_zero_phase_lowpass_has_the_gain_of_two_first_order_passes(frequency_hz):
    # forward and backward through y[k] = y[k-1] + alpha (x[k] - y[k-1]): the gain is |H|^2 with
    # H = alpha / (1 - (1 - alpha) e^-jw), and no phase; the continuous design's 1 / (1 + (f/fc)^2)
    # within 6 % up to four times the 10 Hz corner at 1 kHz sampling
    dt, corner = 1e-3, 10.0
    t = np.arange(0.0, 4.0, dt)
    wave = np.sin(2 * math.pi * frequency_hz * t)
    smooth = lowpass(wave, dt, corner)
    middle = slice(len(t) // 4, 3 * len(t) // 4)  # away from the ends' transients
    alpha = dt / (dt + 1 / (2 * math.pi * corner))
    discrete = abs(alpha / (1 - (1 - alpha) * np.exp(-2j * math.pi * frequency_hz * dt))) ** 2
    amplitude = np.max(np.abs(smooth[middle]))
    assert amplitude == pytest.approx(discrete, rel=2e-3)
    assert amplitude == pytest.approx(1.0 / (1.0 + (frequency_hz / corner) ** 2), rel=0.06)
    lag = np.dot(smooth[middle], np.cos(2 * math.pi * frequency_hz * t[middle]))
    assert abs(lag) < 1e-3 * len(t)  # in phase with the sine: nothing of the cosine in it


def test_the_lowpass_read_in_parts_through_a_scratch_file_is_the_lowpass_of_the_whole(monkeypatch):
    signal = np.cumsum(np.random.default_rng(7).normal(size=1000))
    whole = lowpass(signal, 1e-3, 10.0)
    monkeypatch.setattr(filters, "METRIC_ROWS", 64)  # 16 parts, the scratch on disk
    monkeypatch.setattr(filters, "FILTER_BLOCK", 9)
    reads = []

    def read(start: int, stop: int) -> np.ndarray:
        reads.append((start, stop))
        return signal[start:stop]
    smooth = lowpass_parts(read, len(signal), 1e-3, 10.0)
    assert smooth._array is None and smooth._file is not None
    assert max(stop - start for start, stop in reads) == 64 and len(reads) == 16
    assert np.array_equal(np.concatenate([smooth.read(a, b) for a, b in parts(0, len(signal))]), whole)
    assert np.array_equal(smooth.read(100, 300), whole[100:300])
    smooth.close()
    assert np.array_equal(lowpass(signal, 1e-3, 10.0), whole)  # cut in parts, the same numbers


def test_a_scratch_in_memory_and_on_disk_hold_the_same_values(monkeypatch):
    values = np.random.default_rng(1).normal(size=100)
    monkeypatch.setattr(filters, "METRIC_ROWS", 50)
    for count in (50, 100):  # in memory, then in a file
        scratch = Scratch(count)
        scratch.write(0, values[:count // 2])
        scratch.write(count // 2, values[count // 2:count])
        assert np.array_equal(scratch.read(0, count), values[:count])
        assert np.array_equal(scratch.read(7, 31), values[7:31])
        scratch.close()


def test_a_signal_too_short_to_filter_is_returned_as_a_copy():
    short = np.array([1.0, 2.0])
    out = lowpass(short, 1e-3, 10.0)
    assert np.array_equal(out, short) and out is not short
    three = lowpass(np.array([0.0, 1.0, 0.0]), 1e-3, 10.0)  # from three samples on, filtered
    assert 0.0 < three[1] < 1.0 and three[0] > 0.0


def test_the_vdv_is_the_fourth_root_of_the_integral_of_the_fourth_power():
    dt = 1e-3
    assert vibration_dose_value(np.full(3000, 2.0), dt) == pytest.approx((16.0 * 3.0) ** 0.25, rel=1e-12)
    t = np.arange(0.0, 2.0, dt)
    # a^4 sin^4 over whole periods: a^4 * 3/8 * T
    assert vibration_dose_value(1.5 * np.sin(2 * math.pi * 5.0 * t), dt) == pytest.approx(
        (1.5**4 * 3.0 / 8.0 * 2.0) ** 0.25, rel=1e-9)
    assert vibration_dose_value(-np.full(10, 2.0), dt) == vibration_dose_value(np.full(10, 2.0), dt)


def test_the_engaged_gear_is_the_gear_of_the_clutch_that_holds_more():
    signals = {"clutch1_capacity": np.array([0.0, 0.5, 100.0, 50.0, 50.0, 10.0]),
               "clutch2_capacity": np.array([0.0, 0.9, 10.0, 50.0, 80.0, 1.0]),
               "gear_odd": np.array([1.0, 1.0, 1.0, 3.0, 3.0, 3.0]),
               "gear_even": np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0])}
    gear = engaged_gear(signals.__getitem__)
    assert gear.tolist() == [0, 0, 1, 3, 4, 3]  # open, nearly open, odd holds, a tie (odd), even holds, odd
    edge = {name: np.array([1.0, 1.5]) if "capacity" in name else values[:2] for name, values in signals.items()}
    edge["clutch2_capacity"] = np.zeros(2)
    assert engaged_gear(edge.__getitem__).tolist() == [1, 1]  # 1 N.m holds: the gear is engaged
    assert gear.dtype.kind == "i"
