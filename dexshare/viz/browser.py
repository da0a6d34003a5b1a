"""Screenshots of static pages in headless Chromium, and the colour counts that check a screenshot shows both hands."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dexshare.errors import BrowserError, InvalidViewInputError, MissingDependencyError

#: Chromium flags for rendering WebGL pages on a machine without a GPU or a display.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
    "--hide-scrollbars",
    "--mute-audio",
    # without it the virtual-time screenshot of an animated page sometimes never finishes (see screenshot())
    "--run-all-compositor-stages-before-draw",
)
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The Chromium executable: ``$DEXSHARE_CHROMIUM`` if set, else the first of ``CHROMIUM_NAMES`` on the PATH."""
    env = os.environ.get("DEXSHARE_CHROMIUM")
    if env:
        return env if Path(env).is_file() else None
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(
    page: str | Path,
    png: str | Path,
    *,
    size: tuple[int, int] = (1280, 720),
    virtual_time_ms: int = 4000,
    timeout: float = 180.0,
    attempts: int = 3,
    chromium: str | None = None,
) -> Path:
    """Render the HTML file ``page`` in headless Chromium and save a ``size`` (width, height) PNG to ``png``.

    ``virtual_time_ms`` is the page time Chromium lets pass before the shot (animations advance in it).
    Headless Chromium's virtual-time screenshot of an animated page now and then never finishes; Chromium
    runs with ``--run-all-compositor-stages-before-draw``, which avoids most of those hangs. As a safety net
    ``timeout`` [s] is split over up to
    ``attempts`` runs, each in a fresh profile; a run that overstays its share is killed with all its child
    processes and tried again.

    Raises:
        MissingDependencyError: no Chromium found (Debian: ``apt-get install chromium``).
        BrowserError: Chromium failed, timed out in every attempt, or wrote no image.

    """
    exe = chromium or find_chromium()
    if exe is None:
        raise MissingDependencyError(
            "chromium", "install it (Debian: apt-get install chromium) or set DEXSHARE_CHROMIUM"
        )
    if not isinstance(attempts, int) or isinstance(attempts, bool) or attempts < 1:
        raise InvalidViewInputError("attempts", attempts, "an integer >= 1")
    page = Path(page).resolve()
    if not page.is_file():
        raise InvalidViewInputError("page", str(page), "an existing HTML file")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    per_attempt = timeout / attempts
    for _ in range(attempts):
        if png.exists():
            png.unlink()
        with tempfile.TemporaryDirectory(prefix="dexshare-chromium-") as profile:
            cmd = [
                exe,
                *CHROMIUM_FLAGS,
                f"--user-data-dir={profile}",
                f"--window-size={size[0]},{size[1]}",
                f"--virtual-time-budget={int(virtual_time_ms)}",
                f"--screenshot={png}",
                page.as_uri(),
            ]
            proc = subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
            )
            try:
                out, err = proc.communicate(timeout=per_attempt)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                continue
        if proc.returncode != 0 or not png.is_file():
            raise BrowserError(
                f"chromium exited with {proc.returncode} and {'no' if not png.is_file() else 'an'} image for "
                f"{page}: {(err or out)[-1500:]}"
            )
        return png
    raise BrowserError(f"chromium did not finish rendering {page} in {attempts} attempts of {per_attempt:.0f} s each")


def _kill_group(proc: subprocess.Popen[str]) -> None:
    """Kill a timed-out Chromium and every process it started (its own session), then reap it."""
    import signal

    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        proc.kill()
    proc.communicate()


@dataclass(frozen=True)
class HandPixels:
    """Colour counts of a screenshot, split into its left and right halves.

    Attributes:
        white_left, white_right: near-white pixels (every channel >= 170, spread <= 40) per half.
        cyan_left, cyan_right: cyan pixels (green and blue >= 120, red <= 0.45 of them) per half.
        total: pixels counted.

    """

    white_left: int
    white_right: int
    cyan_left: int
    cyan_right: int
    total: int


def count_hand_pixels(png: str | Path, *, ignore_top: int = 30) -> HandPixels:
    """Count the white and cyan pixels of a screenshot (the human-only and shared-control hands' colours).

    The top ``ignore_top`` rows (meshcat's "Open Controls" bar, white text on black) are left out.
    """
    from PIL import Image

    with Image.open(png) as img:
        rgb = np.asarray(img.convert("RGB"), dtype=np.int32)[ignore_top:]
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    lo, hi = rgb.min(axis=-1), rgb.max(axis=-1)
    white = (lo >= 170) & (hi - lo <= 40)
    cyan = (g >= 120) & (b >= 120) & (r <= 0.45 * np.minimum(g, b))
    half = rgb.shape[1] // 2
    return HandPixels(
        white_left=int(white[:, :half].sum()),
        white_right=int(white[:, half:].sum()),
        cyan_left=int(cyan[:, :half].sum()),
        cyan_right=int(cyan[:, half:].sum()),
        total=int(rgb.shape[0] * rgb.shape[1]),
    )
