"""Finding and downloading the MediaPipe hand-landmarker model bundle (``hand_landmarker.task``).

mediapipe >= 1.2 ships no hand model. :func:`find_hand_model` looks, in order, at:

1. an explicit path (``MediaPipeHandEstimator(model_path=...)``, ``--model``);
2. the ``DEXSHARE_HAND_MODEL`` environment variable;
3. the user cache, ``dexshare.paths.user_cache_dir() / "hand_landmarker.task"``;
4. nothing else: it raises :class:`HandModelNotFoundError` naming the three places above and the command that
   fills the cache, ``dexshare models download`` (:func:`download_hand_model`).

An explicit path or ``DEXSHARE_HAND_MODEL`` that points to a missing file is an error (it is not skipped in
favour of the next place): a typo must not silently select another model. A file that is found must be a
``.task`` bundle (a zip archive holding :data:`BUNDLE_MEMBERS`): :func:`check_hand_model` raises
:class:`HandModelFormatError` otherwise, before MediaPipe is asked to open it.

The download fetches Google's official float16 bundle, version 1 (:data:`HAND_MODEL_URL`), into a temporary
file next to the destination, checks its SHA-256 against :data:`HAND_MODEL_SHA256` and only then renames it
into place, so a failed or corrupted download never leaves a file that :func:`find_hand_model` would accept.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

from dexshare.errors import HandModelFormatError, HandModelNotFoundError, ModelDownloadError

#: Google's official MediaPipe hand-landmarker bundle (float16, version 1).
HAND_MODEL_URL = (
    "https://storage.googleapis.com/mediapipe-models/hand_landmarker/hand_landmarker/float16/1/hand_landmarker.task"
)
#: SHA-256 of that bundle (the same file as ``shared/models/hand_landmarker.task``).
HAND_MODEL_SHA256 = "fbc2a30080c3c557093b5ddfc334698132eb341044ccee322ccf8bcf3607cde1"
HAND_MODEL_ENV = "DEXSHARE_HAND_MODEL"
HAND_MODEL_FILENAME = "hand_landmarker.task"
DOWNLOAD_COMMAND = "dexshare models download"
#: The models a hand-landmarker bundle holds.
BUNDLE_MEMBERS = ("hand_detector.tflite", "hand_landmarks_detector.tflite")


def cached_model_path() -> Path:
    """Where the user cache keeps the bundle: ``user_cache_dir() / "hand_landmarker.task"``."""
    from dexshare.paths import user_cache_dir

    return user_cache_dir() / HAND_MODEL_FILENAME


def find_hand_model(path: str | os.PathLike[str] | None = None) -> Path:
    """The hand-landmarker bundle to use (see the module docstring for the order).

    Raises:
        HandModelNotFoundError: nothing found; the message names the explicit path, ``DEXSHARE_HAND_MODEL``,
            the cache path and ``dexshare models download``.
        HandModelFormatError: the file found is not a ``.task`` bundle (:func:`check_hand_model`).

    """
    cache = cached_model_path()
    looked = [
        f"explicit path: {path}" if path is not None else "explicit path: (none given)",
        f"${HAND_MODEL_ENV}: {os.environ[HAND_MODEL_ENV]}"
        if os.environ.get(HAND_MODEL_ENV)
        else f"${HAND_MODEL_ENV}: (not set)",
        f"user cache: {cache}",
        f"`{DOWNLOAD_COMMAND}` (fills the user cache from {HAND_MODEL_URL})",
    ]
    if path is not None:
        p = Path(path).expanduser()
        if p.exists():
            return check_hand_model(p)
        raise HandModelNotFoundError([looked[0] + " (no such file)", *looked[1:]])
    env = os.environ.get(HAND_MODEL_ENV)
    if env:
        p = Path(env).expanduser()
        if p.exists():
            return check_hand_model(p)
        raise HandModelNotFoundError([looked[0], looked[1] + " (no such file)", *looked[2:]])
    if cache.is_file():
        return check_hand_model(cache)
    raise HandModelNotFoundError(looked)


def not_a_bundle(path: str | os.PathLike[str], problem: str) -> HandModelFormatError:
    """The :class:`HandModelFormatError` for ``path``: what is wrong with it, and where a bundle comes from."""
    return HandModelFormatError(
        f"hand model {os.fspath(path)} is not a MediaPipe .task bundle: {problem}; valid: hand_landmarker.task "
        f"(`{DOWNLOAD_COMMAND}` fetches it)"
    )


def check_hand_model(path: str | os.PathLike[str]) -> Path:
    """``path`` if it is a hand-landmarker ``.task`` bundle (a readable zip archive holding :data:`BUNDLE_MEMBERS`).

    Raises:
        HandModelFormatError: not a regular file, not a zip archive, or a zip without the landmarker models.

    """
    import zipfile

    p = Path(path)
    if not p.is_file():
        raise not_a_bundle(p, "not a regular file")
    try:
        with zipfile.ZipFile(p) as bundle:
            names = set(bundle.namelist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise not_a_bundle(p, f"not a zip archive ({exc})") from None
    missing = [m for m in BUNDLE_MEMBERS if m not in names]
    if missing:
        raise not_a_bundle(p, f"the archive lacks {', '.join(missing)} (it holds {sorted(names)[:6]})")
    return p


def sha256_of(path: str | os.PathLike[str]) -> str:
    """The SHA-256 hex digest of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def download_hand_model(
    dest: str | os.PathLike[str] | None = None,
    *,
    url: str = HAND_MODEL_URL,
    sha256: str = HAND_MODEL_SHA256,
    timeout_s: float = 60.0,
    force: bool = False,
) -> Path:
    """Download the bundle to ``dest`` (default: the user cache) and verify its SHA-256.

    An existing ``dest`` with the right checksum is kept (unless ``force``); one with a wrong checksum is
    replaced.

    Raises:
        ModelDownloadError: the URL cannot be reached or read (the message carries the reason and the URL), or
            the downloaded file's checksum differs from ``sha256`` (nothing is written then).

    """
    target = Path(dest).expanduser() if dest is not None else cached_model_path()
    if target.is_file() and not force and sha256_of(target) == sha256:
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=".hand_landmarker.", suffix=".part", dir=target.parent)
    tmp = Path(tmp_name)
    h = hashlib.sha256()
    try:
        with os.fdopen(fd, "wb") as out:
            try:
                with urllib.request.urlopen(url, timeout=timeout_s) as response:
                    for chunk in iter(lambda: response.read(1 << 20), b""):
                        h.update(chunk)
                        out.write(chunk)
            except (urllib.error.URLError, OSError, ValueError) as exc:
                reason = getattr(exc, "reason", exc)
                raise ModelDownloadError(
                    f"cannot download the hand model from {url}: {reason}; check the network, or download it "
                    f"by hand and set ${HAND_MODEL_ENV} to its path (expected sha256 {sha256})"
                ) from None
        digest = h.hexdigest()
        if digest != sha256:
            raise ModelDownloadError(
                f"the file downloaded from {url} has sha256 {digest}, expected {sha256}; it was discarded"
            )
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target
