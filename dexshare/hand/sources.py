"""Frame sources for the hand estimators: video files, cameras and folders of images, as (index, t [s], RGB).

A video that cannot be opened, or that ends before the frame count in its header (truncated), raises
:class:`~dexshare.errors.VideoSourceError` naming the file and the frame; a camera index that does not open raises
it too (never an empty stream). A FIFO, a device or a socket given as a file is named as what it is.
"""

import math
import os
import time
from collections.abc import Generator, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import VideoSourceError
from dexshare.extras import require
from dexshare.paths import special_file_kind

__all__ = ["IMAGE_SUFFIXES", "classify_source", "read_camera", "read_images", "read_video"]

IMAGE_SUFFIXES = (".bmp", ".jpeg", ".jpg", ".png", ".tif", ".tiff", ".webp")


def classify_source(source: str | os.PathLike[str] | int) -> tuple[str, Any]:
    """``("camera", index)``, ``("video", Path)`` or ``("images", Path)``; raise :class:`VideoSourceError`."""
    if isinstance(source, bool):
        raise VideoSourceError(repr(source), "not a source; valid: a video file, a camera index, a folder of images")
    if isinstance(source, int):
        return "camera", source
    text = os.fspath(source)
    if isinstance(text, str) and text.isdigit() and not Path(text).exists():
        return "camera", int(text)
    path = Path(text).expanduser()
    if path.is_dir():
        return "images", path
    if path.is_file():
        return "video", path
    kind = special_file_kind(path)
    raise VideoSourceError(
        str(source),
        (f"is {kind}, not a regular file or folder" if kind else "no such file or folder")
        + "; valid sources: a video file, a camera index (0, 1, ...), a folder of images",
    )


def read_video(
    path: str | os.PathLike[str], default_fps: float = 30.0
) -> Generator[tuple[int, float, np.ndarray], None, None]:
    """Decode a video file: ``(index, timestamp [s], rgb (H, W, 3) uint8)`` per frame.

    Raises:
        VideoSourceError: the file cannot be opened or decoded (frame 0), or the stream ends before the frame
            count of its header (truncated: the message names the first missing frame).

    """
    cv2 = require("cv2", extra="vision")

    name = os.fspath(path)
    cap = cv2.VideoCapture(name)
    try:
        if not cap.isOpened():
            raise VideoSourceError(
                name, "cannot be opened or decoded as a video (missing, truncated or not a video)", frame=0
            )
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        if not (math.isfinite(fps) and fps > 0):
            fps = default_fps
        expected = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        i = 0
        while True:
            ok, bgr = cap.read()
            if not ok or bgr is None:
                break
            yield i, i / fps, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            i += 1
        if i == 0:
            raise VideoSourceError(name, "no frame could be decoded (unreadable or empty video)", frame=0)
        if expected > 0 and i < expected - 1:
            raise VideoSourceError(
                name, f"the stream ended after {i} of the {expected} frames its header announces (truncated)", frame=i
            )
    finally:
        cap.release()


def read_camera(index: int) -> Iterator[tuple[int, float, np.ndarray]]:
    """Frames of camera ``index``: ``(index, monotonic time since the first frame [s], rgb)``.

    Raises:
        VideoSourceError: the camera does not open, or delivers no frame.

    """
    cv2 = require("cv2", extra="vision")

    cap = cv2.VideoCapture(int(index))
    try:
        if not cap.isOpened():
            raise VideoSourceError(f"camera {index}", "cannot be opened (no such camera, or it is in use)", frame=0)
        t0 = None
        i = 0
        while True:
            ok, bgr = cap.read()
            now = time.monotonic()
            if not ok or bgr is None:
                if i == 0:
                    raise VideoSourceError(f"camera {index}", "opened but delivered no frame", frame=0)
                raise VideoSourceError(f"camera {index}", "stopped delivering frames", frame=i)
            t0 = now if t0 is None else t0
            yield i, now - t0, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            i += 1
    finally:
        cap.release()


def read_images(folder: str | os.PathLike[str], fps: float = 30.0) -> Iterator[tuple[int, float, np.ndarray]]:
    """The images of a folder in name order: ``(index, index / fps [s], rgb)``.

    Raises:
        VideoSourceError: the folder holds no image (the message lists the suffixes), or an image is unreadable.

    """
    cv2 = require("cv2", extra="vision")

    root = Path(folder)
    files = sorted(p for p in root.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    if not files:
        raise VideoSourceError(str(root), f"no image files; valid suffixes: {', '.join(IMAGE_SUFFIXES)}", frame=0)
    for i, f in enumerate(files):
        bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
        if bgr is None:
            raise VideoSourceError(str(f), "cannot be read as an image", frame=i)
        yield i, i / fps, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _with_image(it: Iterator[tuple[int, float, np.ndarray]]) -> Iterator[tuple[int, float, np.ndarray, Any]]:
    """Add MediaPipe's ``mp.Image`` to every frame (built in the reader thread: it copies the pixels)."""
    mp = require("mediapipe", extra="vision")

    for index, t, rgb in it:
        yield index, t, rgb, mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(rgb))


# ---------------------------------------------------------------------------------------------- geometry
