"""Crash-safe multi-file commits for a dataset folder: staged temp files, a redo journal, a writer lock.

An episode commit changes several files (a data file, an episodes file, tasks, stats, info). Each new file
version is first written in full to a temp file beside its target (``<name>.tmp-<token>``: it never ends in
``.parquet`` or ``.json``, so lerobot's globs and readers never see it) and fsync'ed. Then a journal
``meta/dexshare-commit.journal`` listing the (temp, target) pairs is written to its own temp file, fsync'ed
and renamed into place: **that rename is the commit point**. Then every temp file is renamed over its
target, the folders are fsync'ed and the journal is removed.

Recovery (:func:`recover`, run under the writer lock by a writer or a reader that opens the folder):

- a journal exists: the commit happened; finish it (rename the temps that are still there), remove it;
- no journal: temp files are the remains of an interrupted, uncommitted commit; delete them.

A process killed at any point therefore leaves either the old dataset or the new one, never a mix, once
recovery has run. The lock (``.dexshare.lock``, ``flock``) is released by the kernel when its holder dies.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import secrets
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from dexshare.errors import DatasetCorruptError, DatasetLockedError

LOCK_NAME = ".dexshare.lock"
JOURNAL = "meta/dexshare-commit.journal"
TMP_MARK = ".tmp-"


def fsync_dir(path: Path) -> None:
    """Flush a folder to disk (fsync) so that renames and creations in it are durable."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def temp_path(target: Path, token: str) -> Path:
    """The temp file that stages ``target``."""
    return target.with_name(f"{target.name}{TMP_MARK}{token}")


def stage(target: Path, write: Callable[[Path], None], token: str) -> Path:
    """Write a new version of ``target`` to its temp file with ``write(temp)``, fsync it; return the temp."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path(target, token)
    write(tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    return tmp


def stage_bytes(target: Path, data: bytes, token: str) -> Path:
    """:func:`stage` for a bytes payload."""

    def write(path: Path) -> None:
        path.write_bytes(data)

    return stage(target, write, token)


def new_token() -> str:
    """A random token naming one commit's temp files."""
    return f"{os.getpid()}-{secrets.token_hex(4)}"


def commit(root: Path, staged: list[tuple[Path, Path]], *, before_apply: Callable[[], None] | None = None) -> None:
    """Atomically replace each target by its staged temp: ``staged`` is a list of (temp, target).

    ``before_apply`` is called right after the commit point (tests use it to kill the process there).
    """
    journal = root / JOURNAL
    journal.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps({"renames": [[str(t.relative_to(root)), str(d.relative_to(root))] for t, d in staged]})
    jtmp = stage_bytes(journal, payload.encode(), new_token())
    for folder in {t.parent for t, _ in staged}:
        fsync_dir(folder)
    os.replace(jtmp, journal)  # the commit point
    fsync_dir(journal.parent)
    if before_apply is not None:
        before_apply()
    _apply(root, journal)


def _apply(root: Path, journal: Path) -> int:
    try:
        renames = json.loads(journal.read_text())["renames"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DatasetCorruptError(str(root), f"unreadable commit journal {journal}: {exc}") from None
    done = 0
    folders = set()
    for tmp_rel, dst_rel in renames:
        tmp, dst = root / tmp_rel, root / dst_rel
        if tmp.exists():
            os.replace(tmp, dst)
            done += 1
        elif not dst.exists():
            raise DatasetCorruptError(str(root), f"commit journal names {dst_rel}, but neither it nor its temp exist")
        folders.add(dst.parent)
    for folder in folders:
        fsync_dir(folder)
    journal.unlink()
    fsync_dir(journal.parent)
    return done


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` found and did (empty when the folder was clean)."""

    rolled_forward: bool = False
    renamed: int = 0
    removed_temp_files: tuple[str, ...] = ()

    @property
    def clean(self) -> bool:
        """Whether nothing had to be done."""
        return not self.rolled_forward and not self.removed_temp_files


def temp_files(root: Path) -> list[Path]:
    """Temp files left under ``root`` (not the lock or the journal)."""
    out = []
    for sub in ("meta", "data"):
        base = root / sub
        if base.is_dir():
            out += [p for p in base.rglob(f"*{TMP_MARK}*") if p.is_file()]
    return sorted(out)


def recover(root: Path) -> Recovery:
    """Finish a committed but unapplied commit, then delete uncommitted temp files. Hold the lock first."""
    journal = root / JOURNAL
    rolled, renamed = False, 0
    if journal.exists():
        renamed = _apply(root, journal)
        rolled = True
    removed = []
    for p in temp_files(root):
        p.unlink()
        removed.append(str(p.relative_to(root)))
    return Recovery(rolled, renamed, tuple(removed))


class DatasetLock:
    """An exclusive, non-blocking ``flock`` on ``<root>/.dexshare.lock`` (released when the holder dies)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._fd: int | None = None

    def try_acquire(self) -> bool:
        """Take the lock if it is free; return whether it is now held."""
        if self._fd is not None:
            return True
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.root / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        self._fd = fd
        return True

    def acquire(self) -> None:
        """Take the lock or raise :class:`DatasetLockedError`."""
        if not self.try_acquire():
            raise DatasetLockedError(str(self.root))

    def release(self) -> None:
        """Release the lock (no-op when not held)."""
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None


@contextlib.contextmanager
def locked_if_free(root: Path) -> Iterator[bool]:
    """Hold the lock for the block if it is free; yield whether it is held (False: a writer is active)."""
    lock = DatasetLock(root)
    try:
        got = lock.try_acquire()
    except OSError:  # a read-only folder: nobody can be writing it, and nothing can be recovered here
        got = False
    try:
        yield got
    finally:
        lock.release()
