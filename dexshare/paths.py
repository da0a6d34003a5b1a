"""Where dexshare finds its data: robot configs, simulation assets, and the example-robot-data package."""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import Any

from dexshare.errors import MissingDependencyError, OutputNotWritableError

_PACKAGE_DIR = Path(__file__).resolve().parent


def _data_root(name: str) -> Path:
    # A wheel carries the folders inside the package (dexshare/_data/<name>); a source checkout or an editable
    # install finds them at the repository root.
    for candidate in (_PACKAGE_DIR / "_data" / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    return _PACKAGE_DIR.parent / name


def robots_dir() -> Path:
    """The folder of the built-in robot configs (one sub-folder with a ``robot.yaml`` per robot)."""
    return _data_root("robots")


def assets_dir() -> Path:
    """The folder of the simulation assets authored by the project."""
    return _data_root("assets")


def user_cache_dir() -> Path:
    """Dexshare's per-user cache: ``$DEXSHARE_CACHE``, else ``$XDG_CACHE_HOME/dexshare``, else ``~/.cache/dexshare``."""
    if os.environ.get("DEXSHARE_CACHE"):
        return Path(os.environ["DEXSHARE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dexshare"


@functools.lru_cache(maxsize=1)
def example_robot_data_share() -> Path:
    """The ``share/`` folder of the installed ``example-robot-data`` package (URDFs, meshes).

    The package has no Python module; its files live under ``<site-packages>/cmeel.prefix/share``. URDF mesh
    paths of the form ``package://example-robot-data/...`` resolve against this folder.
    """
    for entry in [*sys.path, sys.prefix]:
        for candidate in (Path(entry) / "cmeel.prefix" / "share", Path(entry) / "share"):
            if (candidate / "example-robot-data" / "robots").is_dir():
                return candidate
    raise MissingDependencyError(
        "example-robot-data", "pip install example-robot-data (it ships the Allegro and Panda URDFs dexshare uses)"
    )


def _probe_folder(folder: Path, target: Path, what: str) -> None:
    """Create a temporary file in ``folder``: the one test of writability that holds for root too.

    The file is unnamed where the system offers ``O_TMPFILE`` (Linux), so a process killed during the probe
    leaves nothing in ``folder``; elsewhere it is named and removed at once.
    """
    import tempfile

    try:
        with tempfile.TemporaryFile(prefix=".dexshare-probe-", dir=folder):
            pass
    except OSError as exc:
        reason = f"cannot create files in {folder} ({exc.strerror})"
        raise OutputNotWritableError(str(target), reason, what=what) from None


def check_output_writable(path: str | os.PathLike[str], *, what: str = "output", folder: bool = False) -> Path:
    """``path`` as a :class:`Path` if an output can be written there; call it before any work starts.

    The nearest existing folder on the way to ``path`` must take a new file (files are written next to their
    target and renamed into place, so that folder is where writing happens); a ``folder=True`` output that
    exists must be a folder and take a new file too. Nothing is created or left behind.

    Raises:
        OutputNotWritableError: ``path`` exists and is of the other kind (a folder for a file output, or a file
            for a folder output), a parent is a file, or a folder on the way refuses a new file (read-only,
            no permission).

    """
    target = Path(path).expanduser()
    if folder and target.exists() and not target.is_dir():
        raise OutputNotWritableError(str(target), "it exists and is not a folder", what=what)
    if not folder and target.is_dir():
        raise OutputNotWritableError(str(target), "it is a folder, not a file", what=what)
    parent = target.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputNotWritableError(str(target), f"{parent} is a file, not a folder", what=what)
    _probe_folder(parent, target, what)
    if folder and target.is_dir():
        _probe_folder(target, target, what)
    return target


def special_file_kind(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is when it exists but is neither a regular file nor a folder (``None`` if it does not exist).

    E.g. ``"a FIFO (named pipe)"`` or ``"a character device"`` (``/dev/zero``): sources that have no end or no
    frame count, which the readers do not accept.
    """
    import stat

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "a broken symbolic link" if os.path.islink(path) else None
    except OSError as exc:
        return f"not accessible ({exc.strerror})"
    for test, name in (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) or stat.S_ISDIR(mode) else "not a regular file"


def write_json_atomic(path: str | os.PathLike[str], data: Any, **dump: Any) -> Path:
    """Write ``data`` as JSON (``json.dumps(data, **dump)`` and a final newline) to ``path`` atomically.

    The text goes to a temporary file beside ``path`` (``.<name>.tmp-<pid>``), is fsynced and renamed over
    ``path``: a reader, or a process killed at any point, sees the old file or the new one, never a part. The
    temporary file is removed if anything fails.
    """
    import json

    out = Path(path)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    try:
        with tmp.open("w", encoding="utf-8") as fh:
            fh.write(json.dumps(data, **dump) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def fsync_dir(path: Path) -> None:
    """Flush a folder to disk (fsync) so that renames and creations in it are durable."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
