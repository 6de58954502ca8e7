"""Output folders written safely: a folder held by one writer at a time (`output_lock`), written
whole or not at all (`atomic_folder`: a hidden sibling renamed into place, or, in a mount point,
its entries replaced one by one, the marker last), checked before any work (`check_owned_folder`),
and the work folders of writers that were killed removed (`remove_dead_work_folders`).

The kind of folder (a run's results, baselines, a report) is the caller's: what it owns, its
marker file and the check made before any work (`FolderKind`).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

IN_PLACE_WORK = ".dct-cosim.tmp-"  # the work folder of a result written in place (into a mount point)


def process_alive(pid: int) -> bool:
    """Is there a process with this id (one of another user counts)?"""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_dead_work_folders(folder: Path, prefix: str) -> None:
    """Remove the work folders `prefix<pid>-...` in `folder` whose writing process is gone (killed
    mid-write), and unnamed old ones `prefix...`; a live process's are kept."""
    if not folder.is_dir():
        return
    for work in folder.glob(f"{prefix}*"):
        pid = work.name[len(prefix):].split("-")[0]
        if work.is_dir() and (not pid.isdigit() or not process_alive(int(pid))):
            shutil.rmtree(work, ignore_errors=True)


class OutputBusy(ValueError):
    """Another process is writing into the same output folder."""


@contextmanager
def output_lock(out_dir: Path | str):
    """Hold the output folder `out_dir` for this process (an advisory lock on a hidden sibling
    file, released when the process ends, however it ends): a second writer is refused at once,
    naming the first, instead of writing into or over what the first is making."""
    out = Path(out_dir).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.parent / f".{out.name}.lock"
    while True:
        handle = open(path, "a+")  # noqa: SIM115 - held open for the lock's life
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            handle.close()
            raise OutputBusy(f"{out_dir}: another dct-cosim (process {holder}) is writing there; wait for it "
                             f"or give another --out") from None
        try:  # the lock counts only on the file still at the path: the writer before may have just
            # ended and removed it (another writer then locks the new one)
            if os.fstat(handle.fileno()).st_ino == os.stat(path).st_ino:
                break
        except FileNotFoundError:
            pass
        handle.close()
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        try:
            yield out
        finally:
            with contextlib.suppress(OSError):
                path.unlink()
            fcntl.flock(handle, fcntl.LOCK_UN)
    finally:
        handle.close()


def check_owned_folder(out_dir: Path | str, what: str, owned: set[str] | frozenset[str],
                       is_one: Callable[[Path], bool], option: str = "") -> Path:
    """Fail before any work when a folder of `what` (written whole, see `atomic_folder`) cannot be
    written at `out_dir` (given as `option`): a file, a folder that is not empty and not one of
    these (is_one), or no permission. A symlink is followed."""
    given = Path(out_dir)
    out = given.resolve()
    if out.exists() and not out.is_dir():
        raise OSError(f"{option}{given}: exists and is not a folder")
    if out.is_dir():
        contents = sorted(p.name for p in out.iterdir() if not p.name.startswith(IN_PLACE_WORK))
        foreign = [name for name in contents if name not in owned]
        if contents and (foreign or not is_one(out)):
            raise OSError(f"{option}{given}: holds files that are not {what} ({', '.join((foreign or contents)[:3])}); "
                          f"such a folder is replaced as a whole, so choose an empty one or one of {what}")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OSError(f"{option}{given}: cannot create it ({parent} is not writable)")
    return out


@dataclass(frozen=True)
class FolderKind:
    """A kind of folder written whole: the check made before any work, the names it owns (what
    an in-place write replaces) and its marker (the file written last)."""

    check: Callable[[Path | str], Path]
    owned: frozenset[str]
    marker: str


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


@contextmanager
def atomic_folder(out_dir: Path | str, kind: FolderKind):
    """Write a folder as a whole: files go into a hidden sibling that replaces `out_dir` at the
    end, so a reader sees the old folder or the new one, never a mix. A mount point (a Docker
    volume) cannot be replaced by a rename: the files go into a hidden folder inside it and
    replace the old folder's entries one by one, each whole, the marker (a result's
    metrics.json) last. Leftovers of a killed writer are removed on the next write."""
    out = kind.check(out_dir)
    if out.is_dir() and os.path.ismount(out):
        remove_dead_work_folders(out, IN_PLACE_WORK)
        work = Path(tempfile.mkdtemp(prefix=f"{IN_PLACE_WORK}{os.getpid()}-", dir=out))
        mark = _mark(work)
        try:
            yield work
            _still_there(work, mark)
            for old in out.iterdir():
                if old.name in kind.owned and not (work / old.name).exists():
                    _remove(old)  # (an entry the new folder has not: the folder holds one whole)
            for new in sorted(work.iterdir(), key=lambda p: p.name == kind.marker):
                if new.is_dir() and (out / new.name).is_dir():
                    shutil.rmtree(out / new.name)  # a folder cannot be renamed over a full one
                os.replace(new, out / new.name)
            work.rmdir()
        except BaseException:
            shutil.rmtree(work, ignore_errors=True)
            raise
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_work_folders(out.parent, f".{out.name}.tmp-")  # a killed writer's (a live one's is kept)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=out.parent))
    mark = _mark(work)
    try:
        yield work
        _still_there(work, mark)
        os.chmod(work, 0o755)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=out.parent))
            os.replace(out, old / out.name)
            os.replace(work, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(work, out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


WORK_MARK = ".writer"  # in a work folder while it is written: which writer made it


def _mark(work: Path) -> str:
    """Mark a new work folder as this writer's (a folder made again by a later write has no mark)."""
    token = f"{os.getpid()}-{os.urandom(8).hex()}"
    (work / WORK_MARK).write_text(token)
    return token


def _still_there(work: Path, mark: str) -> None:
    """A work folder removed while it was written (and made again by a later write) holds part
    of the result at most: an error, never put in place. The mark goes before it is."""
    try:
        same = (work / WORK_MARK).read_text() == mark
    except OSError:
        same = False
    if same:
        (work / WORK_MARK).unlink()
    else:
        raise OSError(f"{work}: the work folder was removed while the results were written (by another "
                      "process?); nothing was put in place")
