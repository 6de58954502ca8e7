"""A run's kept samples in memory that does not grow with the run: the spill to disk gives the
same numbers as memory, truncation and the last row work across blocks, a spill folder goes with
its owner, and a spilled run's results are the in-memory run's."""

from __future__ import annotations

import gc
import json
import os
import pickle

import numpy as np
import pytest

from dct_cosim.cosim import recording
from dct_cosim.cosim.recording import Samples


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of 8 rows, at most 20 rows in memory: every path of a long run in a few rows."""
    monkeypatch.setattr(recording, "BLOCK_ROWS", 8)
    monkeypatch.setattr(recording, "IN_MEMORY_ROWS", 20)


def _filled(rows: int, columns: int = 3, in_memory_rows: int | None = None) -> tuple[Samples, np.ndarray]:
    expected = np.arange(rows * columns, dtype=float).reshape(rows, columns) * 0.5
    samples = Samples(columns, in_memory_rows)
    for row in expected:
        samples.append(row)
    return samples, expected


@pytest.mark.parametrize("rows", [0, 1, 7, 8, 9, 20, 21, 40, 103])
def test_rows_read_back_the_same_from_memory_or_from_disk(small_blocks, rows):
    samples, expected = _filled(rows)
    samples.finish()
    assert samples.spilled == (rows > 20)  # spilled once a block handed over takes it past the memory limit
    assert samples.array().shape == (rows, 3) and np.array_equal(samples.array(), expected)
    for i in range(3):
        assert np.array_equal(samples.column(i), expected[:, i])
    for start, stop in ((0, 5), (3, 17), (rows - 2, rows + 10)):
        start = max(start, 0)
        assert np.array_equal(samples.block(start, stop), expected[start:stop])


@pytest.mark.parametrize("chunks", [[0], [3], [8], [5, 3, 11], [7, 1, 0, 30, 2], [41]])
def test_rows_handed_in_bulk_are_the_rows_appended_one_by_one(small_blocks, chunks):
    # (the master's loop hands its kept rows over in bulk: across blocks and the spill alike)
    rows = sum(chunks)
    expected = np.arange(rows * 3, dtype=float).reshape(rows, 3) * 0.5 + 1e-13
    bulk, start = Samples(3), 0
    for count in chunks:
        part = expected[start:start + count]
        bulk.extend([tuple(row) for row in part] if len(chunks) % 2 else list(part))  # tuples (inputs), arrays
        start += count
        assert bulk.rows == start and (not start or np.array_equal(bulk.last(), expected[start - 1]))
    one_by_one, _ = _filled(0)
    for row in expected:
        one_by_one.append(row)
    bulk.finish(), one_by_one.finish()
    assert bulk.spilled == one_by_one.spilled == (rows > 20)
    assert np.array_equal(bulk.array(), expected) and np.array_equal(one_by_one.array(), expected)
    for wrong in ([(1.0, 2.0)], [(1.0, 2.0, 3.0), (1.0, 2.0)], [np.zeros(3), np.zeros(4)],
                  [(1.0, 2.0, 3.0), (1.0,), (1.0, 2.0, 3.0)]):
        with pytest.raises(ValueError, match=r"^rows of 3 numbers expected, got \d+ rows of \d+ numbers in all$"):
            Samples(3).extend(wrong)


@pytest.mark.parametrize("rows, keep", [(30, 29), (30, 24), (30, 3), (17, 16), (17, 5), (16, 8), (50, 0)])
def test_truncation_and_the_last_row_hold_across_blocks_and_the_spill(small_blocks, rows, keep):
    samples, expected = _filled(rows)
    assert np.array_equal(samples.last(), expected[-1])
    samples.truncate(keep)
    if keep:
        assert np.array_equal(samples.last(), expected[keep - 1])
    samples.append(np.full(3, -1.0))  # writing goes on after a truncation
    samples.finish()
    assert np.array_equal(samples.array(), np.vstack([expected[:keep], np.full((1, 3), -1.0)]))


def test_a_spill_folder_goes_with_its_samples_and_a_pickled_copy_reads_it(small_blocks):
    samples, expected = _filled(60)
    samples.finish()
    folder = samples.folder
    assert folder is not None and folder.is_dir() and folder.name.startswith(f"{recording.SPILL_PREFIX}{os.getpid()}-")
    copy = pickle.loads(pickle.dumps(samples))  # what the plot process is sent: the folder, not the rows
    assert len(pickle.dumps(samples)) < 2000
    assert np.array_equal(copy.column(1), expected[:, 1])
    del copy
    gc.collect()
    assert folder.is_dir()  # a copy does not own the folder
    pid = os.fork()
    if pid == 0:  # a forked child that ends (a sweep worker) leaves its parent's folder
        os._exit(0 if folder.is_dir() else 1)
    assert os.waitpid(pid, 0)[1] == 0
    del samples
    gc.collect()
    assert not folder.exists()


def test_a_killed_runs_spill_folder_is_removed_by_the_next_spill(small_blocks, tmp_path, monkeypatch):
    monkeypatch.setattr(recording, "spill_root", lambda: tmp_path)
    dead = tmp_path / f"{recording.SPILL_PREFIX}999999999-x"
    dead.mkdir()
    samples, _ = _filled(40)
    samples.finish()
    assert not dead.exists() and samples.folder is not None and samples.folder.parent == tmp_path


def test_a_spilled_run_writes_the_results_of_the_run_kept_in_memory(tmp_path, monkeypatch, fmu):
    # the short 1-2 upshift, once in memory and once spilled to disk every 512 rows: the same
    # metrics, the same time series; written as a long run (NPZ by default, no CSV)
    from dct_cosim.cli import main
    from dct_cosim.resources import SCENARIO_DIR

    fmu()
    scenario = str(SCENARIO_DIR / "upshift_1_2_short.toml")
    assert main(["run", scenario, "--out", str(tmp_path / "memory"), "--quiet", "--no-plots"]) == 0
    monkeypatch.setattr(recording, "BLOCK_ROWS", 512)
    monkeypatch.setattr(recording, "IN_MEMORY_ROWS", 600)
    spills = []
    real_spill = Samples._spill
    monkeypatch.setattr(Samples, "_spill", lambda self: (spills.append(1), real_spill(self))[1])
    assert main(["run", scenario, "--out", str(tmp_path / "disk"), "--quiet"]) == 0
    assert spills  # it did go to disk
    names = sorted(p.name for p in (tmp_path / "disk").iterdir())
    assert "overview.png" in names
    for name in ("timeseries.csv", "inputs.csv"):  # written block by block from disk: the same bytes
        assert (tmp_path / "memory" / name).read_bytes() == (tmp_path / "disk" / name).read_bytes()
    memory, disk = (np.load(tmp_path / name / "timeseries.npz") for name in ("memory", "disk"))
    assert sorted(memory.files) == sorted(disk.files)
    for name in memory.files:
        assert np.array_equal(memory[name], disk[name]), name
    first, second = (json.loads((tmp_path / name / "metrics.json").read_text()) for name in ("memory", "disk"))
    for metrics in (first, second):
        metrics.pop("wall_s", None)
    assert first == second
    gc.collect()
    assert not list(recording.spill_root().glob(f"{recording.SPILL_PREFIX}{os.getpid()}-*"))  # gone with the run


def test_a_run_of_more_samples_than_a_default_csv_holds_writes_npz_only_unless_asked(tmp_path, monkeypatch, fmu):
    from dct_cosim import cli, cli_commands
    from dct_cosim.resources import SCENARIO_DIR

    fmu()
    monkeypatch.setattr(cli_commands, "CSV_ROWS", 1000)  # the short upshift's 2001 samples are "many"
    scenario = str(SCENARIO_DIR / "upshift_1_2_short.toml")
    assert cli.main(["run", scenario, "--out", str(tmp_path / "long"), "--quiet", "--no-plots"]) == 0
    assert not (tmp_path / "long" / "timeseries.csv").exists() and (tmp_path / "long" / "timeseries.npz").exists()
    assert cli.main(["run", scenario, "--out", str(tmp_path / "asked"), "--quiet", "--no-plots",
                     "--format", "csv"]) == 0
    assert (tmp_path / "asked" / "timeseries.csv").exists()
