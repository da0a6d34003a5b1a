"""Atomic replacement of a checkpoint folder, and reading its files from one and the same folder.

:func:`write_checkpoint_folder` builds the new folder beside the target, fsyncs it and puts it in place with one
rename: ``renameat2(RENAME_EXCHANGE)`` swaps it with an existing folder atomically on Linux; elsewhere (or on a
file system without the exchange) the existing folder is renamed aside first, so a reader between the two
renames finds no checkpoint rather than a mixed one. :func:`read_checkpoint_files` opens the folder once and
reads both files relative to it, so a swap between the two reads cannot mix two saves.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import hashlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from dexshare.errors import CheckpointCorruptError, CheckpointError
from dexshare.paths import fsync_dir

CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders ``a`` and ``b`` atomically; ``False`` where the OS or file system offers no exchange."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def write_checkpoint_folder(path: Path, files: dict[str, bytes]) -> None:
    """Make ``path`` a folder holding exactly ``files`` (name -> content), atomically (see the module docstring).

    Temporary folders of an earlier, killed write of the same ``path`` (``.<name>.tmp-*`` beside it) are removed.

    Raises:
        CheckpointError: the folder cannot be written (the message carries the OS error).

    """
    path = Path(path).absolute()
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        for stale in parent.glob(glob.escape(f".{path.name}.tmp-") + "*"):
            shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=parent))
    except OSError as exc:
        raise CheckpointError(f"cannot write the checkpoint: {exc.strerror}", path=str(path)) from None
    try:
        for name, data in files.items():
            fd = os.open(tmp / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view) :]
                os.fsync(fd)
            finally:
                os.close(fd)
        os.chmod(tmp, 0o755)
        fsync_dir(tmp)
        if path.is_dir():
            if _exchange(tmp, path):
                shutil.rmtree(tmp)  # tmp now holds the previous checkpoint
            else:
                aside = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-old-", dir=parent))
                os.rename(path, aside / "old")
                os.rename(tmp, path)
                shutil.rmtree(aside)
        else:
            os.rename(tmp, path)
        fsync_dir(parent)
    except OSError as exc:
        raise CheckpointError(f"cannot write the checkpoint: {exc.strerror or exc}", path=str(path)) from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def read_checkpoint_files(path: Path, config_name: str, weights_name: str) -> tuple[bytes, bytes | None]:
    """``(config bytes, weights bytes or None if absent)`` read from one opening of the folder ``path``.

    Raises:
        CheckpointError: ``path`` does not exist, is not a folder, has no ``config_name``, or cannot be read.

    """
    path = Path(path)
    if not path.exists():
        raise CheckpointError(
            f"no such folder; valid: a checkpoint folder written by Agent.save ({config_name} + {weights_name})",
            path=str(path),
        )
    if not path.is_dir():
        raise CheckpointError(
            f"is a file, not a checkpoint folder; valid: the folder written by Agent.save ({config_name} + "
            f"{weights_name})",
            path=str(path),
        )

    def read(dir_fd: int, name: str) -> bytes | None:
        try:
            fd = os.open(name, os.O_RDONLY, dir_fd=dir_fd)
        except FileNotFoundError:
            return None
        with os.fdopen(fd, "rb") as f:
            return f.read()

    for _attempt in range(3):  # a folder replaced (and its files removed) while read is read again
        try:
            dir_fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except OSError as exc:
            raise CheckpointError(f"cannot open the folder: {exc.strerror}", path=str(path)) from None
        try:
            config = read(dir_fd, config_name)
            weights = read(dir_fd, weights_name)
        except OSError as exc:
            raise CheckpointError(f"cannot read the checkpoint: {exc.strerror}", path=str(path)) from None
        finally:
            with contextlib.suppress(OSError):
                os.close(dir_fd)
        if config is not None and weights is not None:
            break
    if config is None:
        raise CheckpointError(f"no {config_name} (is this a dexshare agent checkpoint?)", path=str(path))
    return config, weights


def check_checkpoint_target(
    directory: str | Path, config_name: str = CONFIG_FILE, weights_name: str = WEIGHTS_FILE
) -> Path:
    """``directory`` as a :class:`Path` if ``Agent.save`` can write a checkpoint there (call it before training).

    Raises:
        CheckpointError: ``directory`` is a file, or a folder holding files other than a checkpoint's (a save
            replaces the whole folder, so they would be lost; they are left alone).
        OutputNotWritableError: the folder, or the one it is created in, does not take new files.

    """
    from dexshare.paths import check_output_writable

    path = Path(directory)
    if path.exists() and not path.is_dir():
        raise CheckpointError("is a file; valid: a folder path for the checkpoint", path=str(path))
    if path.is_dir():
        other = sorted(p.name for p in path.iterdir() if p.name not in (config_name, weights_name))
        if other:
            raise CheckpointError(
                f"holds files that are not a checkpoint's ({', '.join(other[:5])}); refusing to replace it; "
                f"valid: a new or empty folder, or a checkpoint ({config_name} + {weights_name})",
                path=str(path),
            )
    check_output_writable(path, what="checkpoint folder", folder=True)
    return path


def check_weights_hash(recorded: object, data: bytes, path: Path, config_name: str, weights_name: str) -> None:
    """Raise :class:`CheckpointCorruptError` unless ``data`` (the weights file) has the SHA-256 ``recorded``."""
    actual = hashlib.sha256(data).hexdigest()
    if recorded != actual:
        raise CheckpointCorruptError(
            f"{weights_name} has sha256 {actual[:16]}..., but {config_name} was saved with weights "
            f"{str(recorded)[:16]}...: the two files come from different saves; valid: a checkpoint written whole "
            "by Agent.save",
            path=str(path),
        )


def check_finite_tensors(tensors: dict[str, Any], path: Path, weights_name: str) -> None:
    """Raise :class:`CheckpointCorruptError` naming the floating-point tensors that hold NaN or inf."""
    import torch

    bad = {k: int((~torch.isfinite(v)).sum()) for k, v in tensors.items() if v.is_floating_point()}
    bad = {k: n for k, n in bad.items() if n}
    if bad:
        listed = ", ".join(f"{k} ({n})" for k, n in sorted(bad.items())[:6])
        raise CheckpointCorruptError(
            f"{weights_name} holds non-finite values (NaN or inf) in {len(bad)} tensor(s): {listed}; valid: "
            "finite weights only (a diverged training run saves such weights)",
            path=str(path),
        )
