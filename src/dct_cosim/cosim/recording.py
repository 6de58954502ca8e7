"""A run's kept samples, row by row, in a memory that does not grow with the run's length.

A run appends one row of its signals at each kept sample. The rows are gathered in blocks; while
the run is short the blocks stay in memory (one array at the end, as the results have always
been), and once a run has kept more than `IN_MEMORY_ROWS` rows, every block goes to disk as it
fills, one raw float64 file per signal in a spill folder of the temporary directory. Reading a
signal then reads its file: memory holds one block while the run goes and one signal, or a block
of rows, while the results are written.

A spill folder belongs to the process that made it and goes with its `Samples` (or with the
process: the next run removes the folders of processes no longer alive).

The count of rows is the data itself: the rows handed over plus the rows of the block being
filled (the master stops a run between two steps, never inside an append: `stops_between_steps`)."""

from __future__ import annotations

import bisect
import os
import shutil
import tempfile
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from pathlib import Path

import numpy as np

BLOCK_ROWS = 16_384     # rows gathered before a block is kept or written
IN_MEMORY_ROWS = 1 << 17  # rows kept in memory at most: 131 072 (52 MB for the 50 signals of a run)
SPILL_PREFIX = "dct-cosim-samples-"


def spill_root() -> Path:
    """Where spill folders go: the temporary directory (TMPDIR)."""
    return Path(tempfile.gettempdir())


def _remove(folder: str, owner: int) -> None:
    """Remove a spill folder, in the process that made it only (a forked child that ends does not)."""
    if os.getpid() == owner:
        shutil.rmtree(folder, ignore_errors=True)


class Samples:
    """Rows of `columns` float64 values, appended one at a time; read by column or by block."""

    def __init__(self, columns: int, in_memory_rows: int | None = None) -> None:
        self.columns = columns
        self._handed = 0      # rows handed over: in the kept blocks or written to the spill files
        self.in_memory_rows = IN_MEMORY_ROWS if in_memory_rows is None else in_memory_rows
        self._block = np.empty((BLOCK_ROWS, columns))
        self._fill = 0
        self._blocks: list[np.ndarray] = []  # filled blocks in memory (until spilled)
        self._all: np.ndarray | None = None  # in memory, after finish(): every row
        self.folder: Path | None = None      # the spill folder once spilled
        self._files: list = []

    # -- writing ---------------------------------------------------------------------------------

    @property
    def rows(self) -> int:
        """Rows appended (and not truncated)."""
        return self._handed + self._fill

    def append(self, row) -> None:
        """One row (a sequence or an array of `columns` numbers); counted once its block holds it."""
        if self._fill == len(self._block):
            self._keep_block()
        self._block[self._fill] = row
        self._fill += 1

    def extend(self, rows: Sequence[Sequence[float]] | Sequence[np.ndarray]) -> None:
        """Rows in bulk (each `columns` numbers: arrays, or sequences of numbers): as many `append`s,
        in one copy per block (a list of rows is converted at once: arrays by a concatenation, other
        rows through one iterator, some 2 to 4 times cheaper than a row's assignment each; the
        first and last rows' lengths and the count of numbers are checked, not every row's)."""
        if not len(rows):
            return
        if isinstance(rows[0], np.ndarray):
            values = np.concatenate(rows)
        else:
            values = np.fromiter(chain.from_iterable(rows), np.float64)
        if len(rows[0]) != self.columns or len(rows[-1]) != self.columns or len(values) != len(rows) * self.columns:
            raise ValueError(f"rows of {self.columns} numbers expected, got {len(rows)} rows of "
                             f"{len(values)} numbers in all")
        values = values.reshape(len(rows), self.columns)
        done = 0
        while done < len(values):
            if self._fill == len(self._block):
                self._keep_block()
            take = min(len(self._block) - self._fill, len(values) - done)
            self._block[self._fill:self._fill + take] = values[done:done + take]
            self._fill += take
            done += take

    def _keep_block(self) -> None:
        """Hand the block over (full, or the last one part filled): kept in memory, or written to the
        spill once the run is long."""
        block = self._block[: self._fill]
        if self.folder is None and self.rows <= self.in_memory_rows:
            self._blocks.append(block.copy())
        else:
            if self.folder is None:
                self._spill()
            self._write(block)
        self._handed, self._fill = self._handed + len(block), 0

    def _spill(self) -> None:
        """From now on to disk: a folder of one file per column, the blocks kept so far first."""
        root = spill_root()
        from dct_cosim.folders import remove_dead_work_folders

        remove_dead_work_folders(root, SPILL_PREFIX)  # a killed run's
        self.folder = Path(tempfile.mkdtemp(prefix=f"{SPILL_PREFIX}{os.getpid()}-", dir=root))
        weakref.finalize(self, _remove, str(self.folder), os.getpid())
        self._files = [open(self.folder / f"{i}.f64", "wb") for i in range(self.columns)]  # noqa: SIM115
        for block in self._blocks:
            self._write(block)
        self._blocks = []

    def _write(self, block: np.ndarray) -> None:
        for i, handle in enumerate(self._files):
            handle.write(np.ascontiguousarray(block[:, i]).tobytes())

    def truncate(self, rows: int) -> None:
        """Keep the first `rows` rows (before finish)."""
        if rows >= self.rows:
            return
        if rows >= self._handed:  # within the block being filled: the usual case
            self._fill = rows - self._handed
            return
        self._flush_partial()
        if self.folder is not None:
            for handle in self._files:
                handle.flush()
                os.truncate(handle.fileno(), rows * 8)
                handle.seek(rows * 8)
        else:
            self._blocks = [np.concatenate(self._blocks)[:rows]] if rows else []
        self._handed = rows

    def last(self) -> np.ndarray:
        """A copy of the last row appended (while writing)."""
        if self._fill:
            return self._block[self._fill - 1].copy()
        if self._blocks:
            return self._blocks[-1][-1].copy()
        if self.folder is None or self.rows == 0:
            raise IndexError("no rows")
        row = np.empty(self.columns)
        for i, handle in enumerate(self._files):
            handle.flush()
            row[i] = np.fromfile(self.folder / f"{i}.f64", dtype=np.float64, count=1, offset=(self.rows - 1) * 8)[0]
        return row

    def _flush_partial(self) -> None:
        if self._fill:
            self._keep_block()

    def finish(self) -> Samples:
        """No more rows: in memory, one array of them all; spilled, the files closed."""
        self._flush_partial()
        if self.folder is None:
            self._all = np.concatenate(self._blocks) if self._blocks else np.empty((0, self.columns))
            self._blocks = []
        else:
            for handle in self._files:
                handle.close()
            self._files = []
        self._block = np.empty((0, self.columns))
        return self

    # -- reading (after finish) ---------------------------------------------------------------

    @property
    def spilled(self) -> bool:
        """Are the rows on disk (a long run) rather than in memory?"""
        return self.folder is not None

    def array(self) -> np.ndarray:
        """Every row (rows x columns): the array itself in memory, read whole from disk when spilled."""
        if self._all is not None:
            return self._all
        return self.block(0, self.rows)

    def column(self, index: int) -> np.ndarray:
        """One column, every row (spilled: mapped from its file, read-only; a window of it reads
        only that part)."""
        if self._all is not None:
            return self._all[:, index]
        assert self.folder is not None, "Samples read before finish()"
        if self.rows == 0:
            return np.empty(0)
        return np.memmap(self.folder / f"{index}.f64", dtype=np.float64, mode="r", shape=(self.rows,))

    def column_part(self, index: int, start: int, stop: int) -> np.ndarray:
        """Rows start to stop (stop excluded) of one column, a copy: read from its file when
        spilled, so memory holds the part only (a mapped file's pages stay resident while mapped)."""
        stop = min(stop, self.rows)
        if self._all is not None:
            return self._all[start:stop, index].copy()
        assert self.folder is not None, "Samples read before finish()"
        count = max(stop - start, 0)
        return np.fromfile(self.folder / f"{index}.f64", dtype=np.float64, count=count, offset=start * 8)

    def block(self, start: int, stop: int) -> np.ndarray:
        """Rows start to stop (stop excluded), every column."""
        stop = min(stop, self.rows)
        if self._all is not None:
            return self._all[start:stop]
        assert self.folder is not None, "Samples read before finish()"
        count = max(stop - start, 0)
        out = np.empty((count, self.columns))
        for i in range(self.columns):
            out[:, i] = np.fromfile(self.folder / f"{i}.f64", dtype=np.float64, count=count, offset=start * 8)
        return out

    def __len__(self) -> int:
        return self.rows

    def __getstate__(self) -> dict:
        # a helper process (the plotter) reads a spilled run's files; the folder stays its maker's
        return {name: value for name, value in self.__dict__.items() if name != "_files"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._files = []


@dataclass(frozen=True)
class SampleTimes:
    """The times of a run's kept samples without holding them: sample k at k * every * step_s,
    and, for a run that ended between two kept samples, one more at `last_s`. Each time is computed
    as the whole array would hold it (numpy's int * int * float), so a part equals the array's slice."""

    regular: int               # samples at k * every * step_s, k = 0 .. regular - 1
    every: int                 # steps between two kept samples
    step_s: float
    last_s: float | None = None  # the extra last sample's time

    def __len__(self) -> int:
        return self.regular + (self.last_s is not None)

    def part(self, start: int, stop: int) -> np.ndarray:
        """Times of samples start to stop (excluded)."""
        stop = min(stop, len(self))
        times = np.arange(start, max(stop, start)) * self.every * self.step_s
        if self.last_s is not None and stop == len(self) and stop > start:
            times[-1] = self.last_s
        return times

    def array(self) -> np.ndarray:
        """Every sample's time (memory of the run's length: `part` for a long run)."""
        return self.part(0, len(self))

    def at(self, index: int) -> float:
        """The time of sample `index` (negative counts from the end)."""
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError(f"sample {index} of {len(self)}")
        if self.last_s is not None and index == len(self) - 1:
            return self.last_s
        # int * int * float as numpy's part() computes it (the ints exact, one rounding), without an
        # array per call: the events' and shifts' searches call it some 5 000 times a metrics pass
        return index * self.every * self.step_s

    @property
    def last(self) -> float:
        """The last sample's time."""
        return self.at(-1)

    def first_from(self, time: float) -> int:
        """Index of the first sample at or after `time` (len if none): `searchsorted(.., "left")`."""
        return bisect.bisect_left(range(len(self)), time, key=self.at)

    def first_after(self, time: float) -> int:
        """Index of the first sample after `time` (len if none): `searchsorted(.., "right")`."""
        return bisect.bisect_right(range(len(self)), time, key=self.at)
