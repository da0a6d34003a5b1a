"""Crash-safe commits, isolated readers and atomic creation for a dataset folder.

**Commits.** An episode commit changes several files (a data file, an episodes file, tasks, stats, info). Each
new file version is first written in full to a temp file beside its target (``<name>.tmp-<pid>-<hex>``: it
never ends in ``.parquet`` or ``.json``, so lerobot's globs and readers never see it) and fsync'ed. Then, with
the commit lock held exclusively, a journal ``meta/dexshare-commit.journal`` listing the (temp, target) pairs
is written to its own temp file, fsync'ed and renamed into place: **that rename is the commit point**. Then
every temp file is renamed over its target, the folders are fsync'ed, the journal is removed and the commit
lock is released.

**Locks** (``flock``, released by the kernel when their holder dies), three files in the dataset folder:

- ``.dexshare.lock``: the writer lock, held exclusively by the one :class:`DatasetWriter` of the folder for
  as long as it is open. Readers never take it.
- ``.dexshare.commit.lock``: readers hold it shared while they read files; a commit holds it exclusively
  from writing its journal to removing it. A reader therefore sees the files of one committed state only.
- ``.dexshare.gate.lock``: a commit takes it exclusively before waiting for the commit lock, and readers pass
  it (shared) before taking the commit lock, so that a stream of readers cannot starve a commit.

Waits poll with a deadline (:data:`LOCK_TIMEOUT_S`, then :class:`~dexshare.errors.DatasetBusyError`): a
stopped process holding a lock never hangs the others.

**Recovery** (:func:`recover`, with the commit lock held exclusively):

- a journal exists: its commit happened but its writer died before finishing it; finish it (rename the temps
  that are still there), remove it;
- temp files without a journal are the remains of an interrupted, uncommitted commit; delete them. A writer
  opening the folder (it holds the writer lock, so no other writer is alive) deletes all of them; a reader
  deletes only those whose writer process (the pid in the temp's name) is no longer running.

A process killed at any point therefore leaves either the old dataset or the new one, never a mix, once
recovery has run; readers never see the mix, since a journal can only be seen after its writer died.

**Creation** (:func:`create_folder`): a new dataset is built in a hidden sibling folder
``.<name>.dexshare-new-<pid>-<hex>`` and renamed onto its path in one step, so that a kill during creation
leaves the path as it was; the next creation removes the sibling. An existing empty folder is filled in
place, ``meta/info.json`` last; a kill before that leaves lock and temp files only, which the next writer
recognises as an interrupted creation and removes.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import secrets
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from dexshare.errors import (
    DatasetBusyError,
    DatasetCorruptError,
    DatasetLockedError,
    DatasetPermissionError,
)
from dexshare.paths import fsync_dir

LOCK_NAME = ".dexshare.lock"
COMMIT_LOCK_NAME = ".dexshare.commit.lock"
GATE_LOCK_NAME = ".dexshare.gate.lock"
LOCK_NAMES = (LOCK_NAME, COMMIT_LOCK_NAME, GATE_LOCK_NAME)
JOURNAL = "meta/dexshare-commit.journal"
TMP_MARK = ".tmp-"
NEW_MARK = ".dexshare-new-"
LOCK_TIMEOUT_S = 60.0
"""How long a reader waits for a commit, or a commit for the readers, before DatasetBusyError [s]."""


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
    """A random token naming one commit's temp files: ``<pid>-<hex>`` (the pid tells whether its writer lives)."""
    return f"{os.getpid()}-{secrets.token_hex(4)}"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _token_pid(name: str) -> int | None:
    """The writer pid in a temp file's name, or None when the name carries none."""
    token = name.rsplit(TMP_MARK, 1)[-1]
    head = token.split("-", 1)[0]
    return int(head) if head.isdigit() else None


def commit(
    root: Path, staged: list[tuple[Path, Path]], lock: CommitLock, *, before_apply: Callable[[], None] | None = None
) -> None:
    """Atomically replace each target by its staged temp: ``staged`` is a list of (temp, target).

    Takes ``lock`` exclusively from the journal to its removal. ``before_apply`` is called right after the
    commit point (tests use it to kill the process there).
    """
    journal = root / JOURNAL
    journal.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps({"renames": [[str(t.relative_to(root)), str(d.relative_to(root))] for t, d in staged]})
    jtmp = stage_bytes(journal, payload.encode(), new_token())
    for folder in {t.parent for t, _ in staged}:
        fsync_dir(folder)
    with lock.exclusive():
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


def temp_files(root: Path, *, dead_writers_only: bool = False) -> list[Path]:
    """Temp files left under ``root`` (not the lock or the journal); optionally only those of dead writers."""
    out = []
    for sub in ("meta", "data"):
        base = root / sub
        if base.is_dir():
            out += [p for p in base.rglob(f"*{TMP_MARK}*") if p.is_file()]
    if dead_writers_only:
        out = [p for p in out if (pid := _token_pid(p.name)) is None or not _pid_alive(pid)]
    return sorted(out)


def pending(root: Path) -> bool:
    """Whether a reader has something to recover: a journal, or temp files of writers that are not running."""
    return (root / JOURNAL).exists() or bool(temp_files(root, dead_writers_only=True))


def recover(root: Path, *, as_reader: bool = False) -> Recovery:
    """Finish a committed but unapplied commit, then delete uncommitted temp files.

    Hold the commit lock exclusively first. A writer (``as_reader=False``) holds the writer lock too and deletes
    every temp file; a reader deletes only dead writers' temp files and leaves those it cannot delete (a
    read-only folder), since readers ignore temp files.
    """
    journal = root / JOURNAL
    rolled, renamed = False, 0
    if journal.exists():
        renamed = _apply(root, journal)
        rolled = True
    removed = []
    for p in temp_files(root, dead_writers_only=as_reader):
        try:
            p.unlink()
        except FileNotFoundError:
            continue
        except OSError:
            if not as_reader:
                raise
            continue
        removed.append(str(p.relative_to(root)))
    return Recovery(rolled, renamed, tuple(removed))


def recover_as_reader(root: Path) -> Recovery:
    """:func:`recover` for a reader: takes the commit lock exclusively (creating the lock files if needed).

    Raises :class:`~dexshare.errors.DatasetPermissionError` when a journal cannot be finished (a read-only
    folder): open the folder once with write access to finish it.
    """
    lock = CommitLock(root)
    try:
        with lock.exclusive():
            try:
                return recover(root, as_reader=True)
            except OSError as exc:
                reason = f"finishing the commit of a killed writer needs write access: {exc.strerror or exc}"
                raise DatasetPermissionError(str(root), str(root / "meta"), reason) from None
    finally:
        lock.close()


# ------------------------------------------------------------------------------------------------- locks
def _wait_flock(fd: int, op: int, root: Path, what: str, timeout_s: float) -> None:
    """``flock(fd, op)``, polling until ``timeout_s`` has passed (then :class:`DatasetBusyError`)."""
    deadline = time.monotonic() + timeout_s
    delay = 0.0002
    while True:
        try:
            fcntl.flock(fd, op | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if time.monotonic() > deadline:
                raise DatasetBusyError(str(root), timeout_s, what) from None
            time.sleep(delay)
            delay = min(delay * 2, 0.01)


def _open_lock_file(path: Path, *, create: bool) -> int | None:
    """A descriptor of a lock file: created read-write if ``create``, else read-only; None if it is absent."""
    if create:
        try:
            return os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            if not path.exists():
                raise DatasetPermissionError(str(path.parent), str(path.parent), exc.strerror or str(exc)) from None
    try:
        return os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return None


class CommitLock:
    """The commit lock and gate of a dataset folder (created if absent), held exclusively by :meth:`exclusive`."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._gate: int | None = None
        self._lock: int | None = None
        self._gate = _open_lock_file(root / GATE_LOCK_NAME, create=True)
        self._lock = _open_lock_file(root / COMMIT_LOCK_NAME, create=True)
        if self._gate is None or self._lock is None:  # removed between creating and opening it
            self.close()
            raise DatasetPermissionError(str(root), str(root), "its lock files vanished while being opened")

    @contextlib.contextmanager
    def exclusive(self, timeout_s: float = LOCK_TIMEOUT_S) -> Iterator[None]:
        """Hold the commit lock exclusively: no reader reads and no other commit runs meanwhile."""
        if self._gate is None or self._lock is None:
            raise DatasetCorruptError(str(self.root), "the commit lock was used after close()")
        _wait_flock(self._gate, fcntl.LOCK_EX, self.root, "the commit gate (another commit)", timeout_s)
        try:
            _wait_flock(self._lock, fcntl.LOCK_EX, self.root, "the commit lock (readers)", timeout_s)
        finally:
            fcntl.flock(self._gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(self._lock, fcntl.LOCK_UN)

    def close(self) -> None:
        """Close the lock files (releasing any lock)."""
        for fd in (self._gate, self._lock):
            if fd is not None:
                os.close(fd)
        self._gate = self._lock = None

    def __del__(self) -> None:
        self.close()


@contextlib.contextmanager
def reading(root: Path, timeout_s: float = LOCK_TIMEOUT_S) -> Iterator[bool]:
    """Hold the commit lock shared while reading; yield whether it is held.

    Creates nothing: a folder without the lock file (a dataset no dexshare writer has opened) is read unlocked
    (False); the caller reloads under the lock if the file appears meanwhile.
    """
    lock = _open_lock_file(root / COMMIT_LOCK_NAME, create=False)
    if lock is None:
        yield False
        return
    try:
        gate = _open_lock_file(root / GATE_LOCK_NAME, create=False)
        if gate is not None:
            try:
                _wait_flock(gate, fcntl.LOCK_SH, root, "the commit gate (a commit)", timeout_s)
            finally:
                os.close(gate)  # passing the gate is enough: a waiting commit holds it
        _wait_flock(lock, fcntl.LOCK_SH, root, "the commit lock (a commit)", timeout_s)
        yield True
    finally:
        os.close(lock)


class DatasetLock:
    """The writer lock: an exclusive, non-blocking ``flock`` on ``<root>/.dexshare.lock``.

    Released when the holder dies. The holder writes its pid into the file, which the error of a second
    writer quotes. ``root`` must exist.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._fd: int | None = None

    def try_acquire(self) -> bool:
        """Take the lock if it is free; return whether it is now held."""
        if self._fd is not None:
            return True
        try:
            fd = os.open(self.root / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise DatasetPermissionError(str(self.root), str(self.root), exc.strerror or str(exc)) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        self._fd = fd
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()}\n".encode(), 0)
        return True

    def acquire(self) -> None:
        """Take the lock or raise :class:`DatasetLockedError` (naming the holder's pid)."""
        if not self.try_acquire():
            try:
                holder = (self.root / LOCK_NAME).read_text().strip()
            except OSError:
                holder = ""
            raise DatasetLockedError(str(self.root), holder)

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


# ---------------------------------------------------------------------------------------------- creation
class CreationRaceError(Exception):
    """Another process created the dataset first (internal: the writer then opens it)."""


def _is_creation_remnant(path: Path) -> bool:
    """Whether ``path`` (an entry of a folder without meta/info.json) is what an interrupted creation leaves."""
    if path.name in LOCK_NAMES:
        return path.is_file()
    if path.name not in ("meta", "data") or not path.is_dir() or path.is_symlink():
        return False
    for p in path.rglob("*"):
        if p.is_dir() and not p.is_symlink():
            continue
        if not p.is_file() or not (TMP_MARK in p.name or p.name == Path(JOURNAL).name):
            return False
    return True


def creation_remnants(root: Path) -> list[Path] | None:
    """The entries of ``root`` that an interrupted creation left, or None when ``root`` holds anything else."""
    entries = sorted(root.iterdir())
    return entries if all(_is_creation_remnant(p) for p in entries) else None


def remove_remnants(entries: list[Path]) -> None:
    """Delete what :func:`creation_remnants` listed (the writer lock file last: its holder is the caller)."""
    for p in sorted(entries, key=lambda q: q.name == LOCK_NAME):
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink(missing_ok=True)


def _remove_stale_siblings(root: Path) -> None:
    """Delete the hidden build folders of creations of ``root`` whose process died."""
    prefix = f".{root.name}{NEW_MARK}"
    for p in root.parent.iterdir():
        if not p.name.startswith(prefix) or not p.is_dir():
            continue
        lock = DatasetLock(p)
        try:
            if (p / LOCK_NAME).exists():
                stale = lock.try_acquire()
            else:
                pid = p.name[len(prefix) :].split("-", 1)[0]
                stale = not (pid.isdigit() and _pid_alive(int(pid)))
            if stale:
                shutil.rmtree(p, ignore_errors=True)
        except (OSError, DatasetPermissionError):
            continue
        finally:
            lock.release()


def nearest_existing(path: Path) -> Path:
    """``path`` or its nearest existing ancestor."""
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def create_folder(root: Path, populate: Callable[[Path], None]) -> DatasetLock:
    """Create the dataset folder ``root`` complete or not at all; return its writer lock, held.

    ``populate(folder)`` writes the new dataset's files into the hidden build folder (fsync'ing them); the
    folder is then renamed onto ``root``. An existing (empty) ``root`` is filled in place instead
    (:func:`_create_in_place`). Raises :class:`CreationRaceError` when another process created ``root``
    meanwhile.
    """
    if root.is_dir():
        return _create_in_place(root, populate)
    parent = root.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DatasetPermissionError(str(root), str(nearest_existing(parent)), exc.strerror or str(exc)) from None
    with contextlib.suppress(OSError):
        _remove_stale_siblings(root)
    build = parent / f".{root.name}{NEW_MARK}{new_token()}"
    try:
        build.mkdir()
    except OSError as exc:
        raise DatasetPermissionError(str(root), str(parent), exc.strerror or str(exc)) from None
    lock = DatasetLock(build)
    try:
        lock.acquire()
        CommitLock(build).close()
        populate(build)
        for sub in ("meta", ""):
            if (build / sub).is_dir():
                fsync_dir(build / sub)
        try:
            os.rename(build, root)  # the creation point: onto nothing or an empty folder
        except OSError as exc:
            if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                raise CreationRaceError(str(root)) from None
            if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
                raise DatasetPermissionError(str(root), str(root), exc.strerror or str(exc)) from None
            raise
        fsync_dir(parent)
    except BaseException:
        lock.release()
        shutil.rmtree(build, ignore_errors=True)
        raise
    lock.root = root
    return lock


def _create_in_place(root: Path, populate: Callable[[Path], None]) -> DatasetLock:
    """Create the dataset in the existing empty folder ``root`` (a mount point, say, whose parent is read-only).

    The files appear in order: the lock files, then ``meta/info.json`` by one rename. A kill before that
    rename leaves lock files and temps only, which :func:`creation_remnants` recognises and the next writer
    removes.
    """
    lock = DatasetLock(root)
    lock.acquire()
    try:
        if any(p.name not in LOCK_NAMES for p in root.iterdir()):
            raise CreationRaceError(str(root))
        CommitLock(root).close()
        populate(root)
        for sub in ("meta", ""):
            if (root / sub).is_dir():
                fsync_dir(root / sub)
    except OSError as exc:
        lock.release()
        raise DatasetPermissionError(str(root), str(root), exc.strerror or str(exc)) from None
    except BaseException:
        lock.release()
        raise
    return lock


def check_writable(root: Path) -> None:
    """Raise :class:`DatasetPermissionError` unless a dataset can be created or appended at ``root``.

    Probes by creating and removing a folder in ``root`` (or, when it does not exist yet, in its nearest
    existing ancestor); leaves nothing behind.
    """
    folder = nearest_existing(root)
    if not folder.is_dir():
        raise DatasetPermissionError(str(root), str(folder), "it is a file, not a folder")
    probe = folder / f".dexshare-write-probe-{new_token()}"
    try:
        probe.mkdir()
    except OSError as exc:
        raise DatasetPermissionError(str(root), str(folder), exc.strerror or str(exc)) from None
    probe.rmdir()
