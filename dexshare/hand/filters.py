"""Filters on keypoints or joint outputs: low-pass, One-Euro, and hand-lost handling.

Every filter works on arrays of any fixed shape ((21, 3) keypoints, (nq,) joints) and keeps its own state;
``reset()`` forgets it. :class:`TrackingGuard` holds the last command while the hand is lost, flags
``tracking_lost``, and on re-acquisition blends from the held command to the new one over ``blend_frames``
frames so that the output does not jump.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError, InvalidKeypointsError


def _check(x: Any, shape: tuple[int, ...] | None) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if shape is not None and arr.shape != shape:
        raise InvalidKeypointsError(f"filter input: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidKeypointsError("filter input: non-finite values (NaN or inf); all must be finite")
    return arr


class LowPassFilter:
    """First-order low-pass ``y = y + alpha (x - y)`` with ``alpha`` in (0, 1] (1 = no filtering)."""

    def __init__(self, alpha: float) -> None:
        if not 0.0 < alpha <= 1.0:
            raise InvalidFieldError("alpha", alpha, "a smoothing factor in (0, 1]")
        self.alpha = float(alpha)
        self.y: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the state: the next input passes through unchanged."""
        self.y = None

    def __call__(self, x: Any, t: float | None = None) -> np.ndarray:
        """Filter one sample (``t`` is accepted for a common signature and unused)."""
        arr = _check(x, None if self.y is None else self.y.shape)
        self.y = arr.copy() if self.y is None else self.y + self.alpha * (arr - self.y)
        return self.y.copy()


class OneEuroFilter:
    """The One-Euro filter (Casiez et al., CHI 2012): a low-pass whose cut-off rises with the speed.

    Args:
        min_cutoff: cut-off frequency [Hz] at rest (lower: smoother, more lag).
        beta: how fast the cut-off rises with speed [1/(unit)] (higher: less lag on fast motion).
        d_cutoff: cut-off [Hz] of the speed estimate.

    """

    def __init__(self, min_cutoff: float = 1.0, beta: float = 0.0, d_cutoff: float = 1.0) -> None:
        for name, v in (("min_cutoff", min_cutoff), ("d_cutoff", d_cutoff)):
            if not (math.isfinite(v) and v > 0):
                raise InvalidFieldError(name, v, "a positive frequency [Hz]")
        if not (math.isfinite(beta) and beta >= 0):
            raise InvalidFieldError("beta", beta, "a finite number >= 0")
        self.min_cutoff, self.beta, self.d_cutoff = float(min_cutoff), float(beta), float(d_cutoff)
        self.x: np.ndarray | None = None
        self.dx: np.ndarray | None = None
        self.t: float | None = None

    @staticmethod
    def _alpha(cutoff: np.ndarray | float, dt: float) -> np.ndarray:
        tau = 1.0 / (2 * math.pi * np.asarray(cutoff))
        return 1.0 / (1.0 + tau / dt)

    def reset(self) -> None:
        """Forget the state."""
        self.x = self.dx = None
        self.t = None

    def __call__(self, x: Any, t: float) -> np.ndarray:
        """Filter the sample ``x`` taken at time ``t`` [s] (times must increase)."""
        arr = _check(x, None if self.x is None else self.x.shape)
        if self.x is None or self.t is None:
            self.x, self.dx, self.t = arr.copy(), np.zeros_like(arr), float(t)
            return arr.copy()
        dt = float(t) - self.t
        if not dt > 0:
            raise InvalidFieldError("t", t, f"a time after the previous sample's {self.t} [s]")
        dx = (arr - self.x) / dt
        prev_dx = np.zeros_like(arr) if self.dx is None else self.dx
        self.dx = prev_dx + self._alpha(self.d_cutoff, dt) * (dx - prev_dx)
        cutoff = self.min_cutoff + self.beta * np.abs(self.dx)
        self.x = self.x + self._alpha(cutoff, dt) * (arr - self.x)
        self.t = float(t)
        return self.x.copy()


class TrackingGuard:
    """Hand-lost handling for a command stream (joints or actions).

    ``update(x)`` with a fresh command returns it (blended towards it for ``blend_frames`` frames after a loss);
    ``update(None)`` (no hand this frame) returns the last command and flags ``tracking_lost``. Before the
    first command there is nothing to hold: ``update(None)`` returns ``None`` with ``tracking_lost``.
    """

    def __init__(self, blend_frames: int = 5) -> None:
        if not (isinstance(blend_frames, int) and blend_frames >= 0):
            raise InvalidFieldError("blend_frames", blend_frames, "an integer >= 0")
        self.blend_frames = blend_frames
        self.last: np.ndarray | None = None
        self.lost_frames = 0
        self._blend_from: np.ndarray | None = None
        self._blend_left = 0

    def reset(self) -> None:
        """Forget everything."""
        self.last, self.lost_frames, self._blend_from, self._blend_left = None, 0, None, 0

    def update(self, x: Any | None) -> tuple[np.ndarray | None, dict[str, Any]]:
        """The command to execute and ``{"tracking_lost", "lost_frames", "reacquiring"}``."""
        if x is None:
            self.lost_frames += 1
            held = None if self.last is None else self.last.copy()
            return held, {"tracking_lost": True, "lost_frames": self.lost_frames, "reacquiring": False}
        arr = _check(x, None if self.last is None else self.last.shape)
        if self.lost_frames and self.last is not None and self.blend_frames:
            self._blend_from, self._blend_left = self.last.copy(), self.blend_frames
        self.lost_frames = 0
        reacquiring = self._blend_left > 0 and self._blend_from is not None
        if reacquiring and self._blend_from is not None:
            a = 1.0 - self._blend_left / (self.blend_frames + 1)
            out = (1 - a) * self._blend_from + a * arr
            self._blend_left -= 1
            self._blend_from = out
        else:
            out = arr
        self.last = out.copy()
        return out, {"tracking_lost": False, "lost_frames": 0, "reacquiring": reacquiring}
