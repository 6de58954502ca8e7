"""The file validator (files.py): every message names the file, the key, what was expected and what
was found; TOML read and written, dotted paths, atomic writes, JSON without non-finite numbers."""

from __future__ import annotations

import math
import stat
import tomllib
from pathlib import Path

import numpy as np
import pytest

from dct_cosim.files import (
    KeyRead,
    ScenarioError,
    Table,
    dump_toml,
    finite_json,
    in_range,
    positive,
    read_toml_file,
    read_with_overrides,
    split_path,
    write_atomic,
)

FILE = Path("/data/launch.toml")  # named in the messages, never opened


def message(call) -> str:
    with pytest.raises(ScenarioError) as caught:
        call()
    return str(caught.value)


WRONG = [  # kind, a value that is not of that kind, how the message describes the value
    ("number", True, "bool True"), ("number", math.inf, "float inf"), ("number", "1", "str '1'"),
    ("integer", 1.5, "float 1.5"), ("integer", True, "bool True"),
    ("string", 3, "int 3"), ("boolean", "yes", "str 'yes'"), ("boolean", 1, "int 1"),
    ("table", [1], "a list of 1"), ("tables", {}, "a table"), ("tables", [{}, 1], "a list of 2"),
    ("numbers", [], "a list of 0"), ("numbers", [1.0, "a"], "a list of 2"), ("numbers", 2.0, "float 2.0"),
    ("pairs", [], "a list of 0"), ("pairs", [[0.0, 1.0], [1.0]], "a list of 2"),
    ("pairs", [[0.0, 1.0, 2.0]], "a list of 1"),
    ("pairs", [[0.0, True]], "a list of 1"), ("pairs", [[0.0, "a"]], "a list of 1"), ("pairs", {"a": 1}, "a table"),
]


@pytest.mark.parametrize("kind, value, found", WRONG)
def test_a_value_of_the_wrong_kind_is_one_error_naming_file_key_expectation_and_value(kind, value, found):
    table = Table({"x": value}, FILE, "launch.")
    assert message(lambda: table.get("x", kind)) == f"{FILE}: key 'launch.x': expected {kind}, found {found}"


def test_a_missing_key_and_a_failed_check_say_what_was_expected():
    table = Table({"x": 1.5, "y": 0.0, "z": 2.0}, FILE, "launch.")
    assert message(lambda: table.get("t", "number", expected="a duration in s")) == (
        f"{FILE}: key 'launch.t': expected a duration in s, found nothing (missing)")
    assert message(lambda: table.get("x", "number", check=in_range(0, 1))) == (
        f"{FILE}: key 'launch.x': expected a number in 0..1, found float 1.5")
    assert message(lambda: table.get("y", "number", check=positive)) == (
        f"{FILE}: key 'launch.y': expected a number > 0, found float 0.0")
    assert message(lambda: table.get("z", "number", check=lambda v: v < 1.0)) == (  # a bare function: the kind
        f"{FILE}: key 'launch.z': expected number, found float 2.0")
    assert table.get("y", "number", check=in_range(0, 1)) == 0.0 and in_range(0, 1)(1.0)  # both ends inside
    assert table.get("w", "number", default=3.0) == 3.0


def test_pairs_are_read_as_tuples_and_their_times_must_increase_strictly():
    assert Table({"t": [[0, 1], [1, 2.5]]}, FILE).get("t", "pairs") == [(0.0, 1.0), (1.0, 2.5)]
    table = Table({"throttle": [[0.0, 0.1], [0.0, 0.2]]}, FILE, "driver.")
    assert message(lambda: table.get("throttle", "pairs", expected="throttle values in 0..1")) == (
        f"{FILE}: key 'driver.throttle': expected throttle values in 0..1 with strictly increasing times, "
        "found a list of 2")


def test_the_tables_of_a_list_name_the_file_and_their_index():
    shifts = Table({"shift": [{"to_gear": 2}, {"to_gear": "3"}]}, FILE).get("shift", "tables")
    assert shifts[0].get("to_gear", "integer") == 2
    assert message(lambda: shifts[1].get("to_gear", "integer")) == (
        f"{FILE}: key 'shift[1].to_gear': expected integer, found str '3'")


def test_every_key_asked_for_is_recorded_while_readings_are_kept():
    Table.readings = []  # as the docs site does, to document the file formats
    try:
        table = Table({"a": 1.0, "b": {"c": True}}, FILE)
        table.get("a", "number", check=positive)
        table.get("b", "table").get("c", "boolean", default=False)
        table.get("d", "string", default="x", expected="a name")
        recorded = list(Table.readings)
    finally:
        Table.readings = None
    assert recorded == [KeyRead(FILE, "a", "number", ..., "a number > 0"), KeyRead(FILE, "b", "table", ..., "table"),
                        KeyRead(FILE, "b.c", "boolean", False, "boolean"), KeyRead(FILE, "d", "string", "x", "a name")]


def test_a_file_key_says_what_is_wrong_with_the_path(tmp_path):
    here = tmp_path / "scenario.toml"
    (tmp_path / "vehicles").mkdir()
    (tmp_path / "vehicle.toml").write_text("")
    table = Table({"vehicle": "vehicle.toml", "folder": "vehicles", "absent": "none.toml", "number": 3}, here)
    assert table.file("vehicle") == (tmp_path / "vehicle.toml").resolve()
    assert message(lambda: table.file("folder")) == (
        f"{here}: key 'folder': expected an existing file, found 'vehicles' ({tmp_path.resolve()}/vehicles is a "
        "folder)")
    assert message(lambda: table.file("absent")) == (
        f"{here}: key 'absent': expected an existing file, found 'none.toml' ({tmp_path.resolve()}/none.toml does "
        "not exist)")
    assert message(lambda: table.file("number")) == f"{here}: key 'number': expected a path to a TOML file, found int 3"


def test_an_unknown_key_is_named_with_the_keys_that_are_known():
    table = Table({"b": 1, "a": 2, "zz": 3, "c": 4}, FILE, "launch.")
    for key in ("b", "a", "c"):
        table.get(key, "integer")
    assert message(table.finish) == f"{FILE}: unknown key 'launch.zz' (expected one of: a, b, c)"


def test_a_toml_file_that_cannot_be_read_is_one_error_naming_it_and_the_line(tmp_path):
    assert message(lambda: read_toml_file(tmp_path)) == f"{tmp_path}: is a folder, expected a TOML file"
    latin = tmp_path / "latin1.toml"
    latin.write_bytes(b'name = "a"\n\n# caf\xe9\n')
    assert message(lambda: read_toml_file(latin)) == (
        f"{latin}: line 3: not UTF-8 text (byte 0xe9); save the file as UTF-8")
    marked = tmp_path / "bom.toml"
    marked.write_bytes(b"\xef\xbb\xbfname = 'a'\n")  # a byte-order mark, as editors on Windows write
    assert read_toml_file(marked) == {"name": "a"}


def test_dump_toml_writes_what_tomllib_reads_back():
    data = {"name": 'a "quoted" name', "kp": 1.5, "n": 3, "on": True, "off": False, "vehicle.m": 1400.0,
            "map": [[1.0, 2.0], [3.0, 4.0]], "launch": {"pid": {"kp": 0.5}, "ramp_s": 0.2}, "shift": {"ki": 1.0}}
    assert tomllib.loads(dump_toml(data)) == data
    assert dump_toml({"kp": 1.0, "on": True, "ramp_s": [1, 2]}) == "kp = 1.0\non = true\nramp_s = [1, 2]\n"
    assert dump_toml({"a": {"b": {"c": False}}}) == "\n[a]\n\n[a.b]\nc = false\n"
    assert dump_toml({}) == ""
    with pytest.raises(TypeError, match=r"^cannot write tuple to TOML$"):
        dump_toml({"x": (1.0, 2.0)})


def test_a_value_is_varied_by_its_dotted_path_and_a_path_that_does_not_fit_is_named(tmp_path):
    path = tmp_path / "calibration.toml"
    path.write_text("flag = true\nratio = [[1.0, 2.0], [3.0, 4.0]]\n[launch]\nkp = 1.0\n")
    data = read_with_overrides(path, {"launch.kp": 2.0, "ratio[1][0]": 5.0})
    assert data == {"flag": True, "ratio": [[1.0, 2.0], [5.0, 4.0]], "launch": {"kp": 2.0}}
    assert split_path("power_on_upshift.ratio[2][0]") == ["power_on_upshift", "ratio", 2, 0]
    for key, stop in (("launch.ki", "'ki'"), ("ratio[2]", "2"), ("launch[0]", "0"), ("ratio.x", "'x'")):
        assert message(lambda key=key: read_with_overrides(path, {key: 1.0})) == (
            f"{path}: no value at '{key}' to vary (stopped at {stop})")
    for key, value, holds in (("launch", 1.0, "a table"), ("ratio", 1.0, "a list of 2"), ("flag", 1, "bool True"),
                              ("launch.kp", False, "float 1.0")):
        assert message(lambda key=key, value=value: read_with_overrides(path, {key: value})) == (
            f"{path}: '{key}' holds {holds}, cannot set it to {value!r}")


def test_write_atomic_writes_whole_files_readable_by_all_and_through_links(tmp_path):
    target = tmp_path / "new" / "deeper" / "result.json"
    write_atomic(target, b"first")
    write_atomic(target, b"second")
    assert target.read_bytes() == b"second" and stat.S_IMODE(target.stat().st_mode) == 0o644
    assert [p.name for p in target.parent.iterdir()] == ["result.json"]  # no temporary left behind
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "real.json")  # dangling
    write_atomic(link, b"through")
    assert link.is_symlink() and (tmp_path / "real.json").read_bytes() == b"through"


def test_a_failed_atomic_write_raises_its_error_and_leaves_no_temporary(tmp_path):
    (tmp_path / "result").mkdir()  # a folder where the file should go: the rename fails
    with pytest.raises(IsADirectoryError):
        write_atomic(tmp_path / "result", b"data")
    assert [p.name for p in tmp_path.iterdir()] == ["result"]


def test_finite_json_turns_numbers_that_are_not_finite_into_null():
    value = {"a": [1.0, math.nan, (math.inf, 2)], "b": {"c": np.float64(-np.inf), "d": np.float32(1.5)}, "e": "x"}
    assert finite_json(value) == {"a": [1.0, None, [None, 2]], "b": {"c": None, "d": 1.5}, "e": "x"}
