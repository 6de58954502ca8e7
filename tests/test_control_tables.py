"""The controller's calibration tables (control/tables.py): 1-D and 2-D interpolation held at the
edges, their names in errors, copies and pickles, and the step sampler's blocks."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from dct_cosim.control.tables import StepSampler, Table1D, Table2D, half_cosine


def test_half_cosine_rises_smoothly_from_0_to_1_and_holds_outside():
    assert [half_cosine(x) for x in (-1.0, 0.0, 1.0, 2.0)] == [0.0, 0.0, 1.0, 1.0]
    assert half_cosine(0.5) == pytest.approx(0.5)
    assert half_cosine(0.25) == pytest.approx(0.5 * (1.0 - math.cos(math.pi / 4)))


def test_a_malformed_table_is_refused_by_its_name():
    with pytest.raises(ValueError, match=r"^shift map: breakpoints must increase strictly$"):
        Table1D([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], name="shift map")
    for x, y in (([0.0, 1.0], [1.0, 2.0, 3.0]), ([], []), ([[0.0, 1.0], [2.0, 3.0]], [[0.0, 1.0], [2.0, 3.0]])):
        with pytest.raises(ValueError, match=r"^table: x and y must be equal-length lists of numbers$"):
            Table1D(x, y)


def test_a_table_keeps_its_name_and_values_through_a_pickle_and_samples_as_floats():
    table = Table1D([0.0, 1.0, 2.0], [0.0, 10.0, 0.0], name="launch torque")
    again = pickle.loads(pickle.dumps(table))
    assert again.name == "launch torque" and [again(x) for x in (-1.0, 0.5, 1.5, 3.0)] == [0.0, 5.0, 5.0, 0.0]
    assert Table1D([2], [7]).sample(np.array([0.0, 9.0])).dtype == np.float64  # given integers


KNOTS_1, KNOTS_2 = [0.0, 1.0, 3.0], [0.0, 10.0]
VALUES = [[0.0, 10.0], [100.0, 110.0], [300.0, 330.0]]


def test_a_2d_table_interpolates_bilinearly_and_holds_its_edges():
    table = Table2D(KNOTS_1, KNOTS_2, VALUES, name="map")
    assert table(0.5, 5.0) == 55.0 and table(2.0, 10.0) == 220.0
    assert table(-1.0, 20.0) == 10.0 and table(9.0, -5.0) == 300.0


def test_a_2d_table_keeps_its_name_and_values_through_a_pickle():
    # (its copy once left out the second axis's knots: every copy or pickle failed)
    again = pickle.loads(pickle.dumps(Table2D(KNOTS_1, KNOTS_2, VALUES, name="map")))
    assert again.name == "map" and again(0.5, 5.0) == 55.0


def test_a_2d_table_is_read_from_a_models_flattened_parameters():
    parameters = {"map.knots_1[3]": 3.0, "map.knots_1[1]": 0.0, "map.knots_1[2]": 1.0,  # in any order
                  "map.knots_2[2]": 10.0, "map.knots_2[1]": 0.0, "other.knots_1[1]": 99.0}
    parameters |= {f"map.values[{i + 1},{j + 1}]": v for i, row in enumerate(VALUES) for j, v in enumerate(row)}
    table = Table2D.from_parameters(parameters, "map")
    assert table.name == "map" and table.knots_1 == KNOTS_1
    assert table(0.5, 5.0) == 55.0 and table(2.0, 10.0) == 220.0 and table(9.0, 20.0) == 330.0


def test_a_malformed_2d_table_is_refused_by_its_name():
    with pytest.raises(ValueError, match=r"^table: one row of values per knot of the first input$"):
        Table2D([0.0, 1.0], [0.0, 1.0], [[0.0, 1.0]])
    with pytest.raises(ValueError, match=r"^map: breakpoints must increase strictly$"):
        Table2D([1.0, 0.0], [0.0, 1.0], [[0.0, 1.0], [2.0, 3.0]], name="map")  # refused made, not first used
    with pytest.raises(ValueError, match=r"^map: breakpoints must increase strictly$"):
        Table2D([0.0, 1.0], [1.0, 0.0], [[0.0, 1.0], [2.0, 3.0]], name="map")
    with pytest.raises(ValueError, match=r"^table: x and y must be equal-length lists of numbers$"):
        Table2D([0.0, 1.0], [0.0, 1.0], [[0.0, 1.0], [2.0]])


def test_a_step_sampler_evaluates_one_block_for_the_reads_within_it_also_repeated_and_resumed():
    calls = []

    def function(times):
        calls.append(times.tolist())
        return (2.0 * times,)

    sampler = StepSampler(function, 0.25, block=4)
    for t in (5.0, 5.0, 5.25, 5.25, 5.5, 5.75):  # a run resumed at 5 s, each step read twice
        assert sampler(t) == (2.0 * t,)
    assert calls == [[5.0, 5.25, 5.5, 5.75]]


def test_a_step_sampler_read_out_of_order_gives_the_value_at_the_time_asked():
    sampler = StepSampler(lambda times: (10.0 * times,), 0.5, block=8)
    for t in (0.0, 2.0, 0.5, 3.0, 1.0):
        assert sampler(t) == (10.0 * t,)


def test_a_step_sampler_takes_blocks_of_one_and_refuses_an_empty_block_or_step():
    sampler = StepSampler(lambda times: (times + 1.0,), 0.5, block=1)
    assert [sampler(k * 0.5) for k in range(3)] == [(1.0,), (1.5,), (2.0,)]
    for step, block in ((0.5, 0), (0.0, 10), (-0.5, 10), (math.nan, 10)):
        with pytest.raises(ValueError, match=r"^a step sampler needs a positive step and block$"):
            StepSampler(lambda times: (times,), step, block)
