"""Input checks shared by the agents and blenders: shapes, dimensions, finiteness, random generators."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dexshare.errors import NonFiniteError, ShapeMismatchError, StateDimensionError

RngLike = np.random.Generator | int | None


def as_generator(rng: RngLike, default: np.random.Generator) -> np.random.Generator:
    """A numpy Generator from ``rng``: a Generator as is, an int as a seed, ``None`` the object's own stream."""
    if rng is None:
        return default
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise ShapeMismatchError("rng", (), ["a numpy.random.Generator", "an int seed", "None"])


def check_finite(name: str, x: np.ndarray) -> None:
    """Raise :class:`NonFiniteError` if ``x`` holds NaN or inf."""
    if math.isfinite(float(np.sum(x))):  # one reduction; a NaN or inf anywhere makes the sum non-finite
        return
    bad = int(np.size(x) - np.count_nonzero(np.isfinite(x)))
    if bad:  # (a finite but huge array can overflow the sum: then there is nothing to report)
        raise NonFiniteError(name, bad)


def as_batch(name: str, x: Any, dim: int, *, error: type[ShapeMismatchError] = ShapeMismatchError) -> np.ndarray:
    """``x`` as a float64 (B, dim) array from (dim,) or (B, dim); raise a named error on a wrong shape or NaN."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeMismatchError(name, (), [f"({dim},)", f"(B, {dim})"]) from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise ShapeMismatchError(name, arr.shape, [f"({dim},)", f"(B, {dim}) with B >= 1"])
    if arr.shape[1] != dim:
        raise error(name, arr.shape, [f"({dim},)", f"(B, {dim})"])
    check_finite(name, arr)
    return arr


def as_states(x: Any, dim: int, name: str = "state") -> np.ndarray:
    """States as (B, dim); a wrong last dimension raises :class:`StateDimensionError`."""
    return as_batch(name, x, dim, error=StateDimensionError)


def training_arrays(
    states: Any, actions: Any, episode_ends: Any, *, smooth: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate a dataset: states (N, S), actions (N, D), episode_ends (E,) increasing ending at N.

    ``episode_ends`` follows the zarr/Diffusion Policy convention: the exclusive end index of every episode,
    so the last entry is N. ``None`` means one episode. ``smooth`` > 1: the actions returned are
    :func:`smooth_episodes` of the given ones over that window (a new array; the input is not changed).
    """
    s = np.asarray(states, dtype=np.float64)
    a = np.asarray(actions, dtype=np.float64)
    if s.ndim != 2 or s.shape[0] < 2:
        raise ShapeMismatchError("states", s.shape, ["(N, S) with N >= 2"])
    if a.ndim != 2 or a.shape[0] != s.shape[0]:
        raise ShapeMismatchError("actions", a.shape, [f"({s.shape[0]}, D) (one action per state)"])
    check_finite("states", s)
    check_finite("actions", a)
    n = s.shape[0]
    if episode_ends is None:
        ends = np.array([n], dtype=np.int64)
    else:
        ends = np.asarray(episode_ends)
        if ends.ndim != 1 or ends.size == 0 or not np.issubdtype(ends.dtype, np.integer):
            raise ShapeMismatchError("episode_ends", ends.shape, ["(E,) integers, the exclusive end of each episode"])
        ends = ends.astype(np.int64)
        if ends[-1] != n or np.any(np.diff(ends) <= 0) or ends[0] <= 0:
            raise ShapeMismatchError(
                "episode_ends", ends.shape, [f"strictly increasing positive ends whose last entry is N = {n}"]
            )
    return s, smooth_episodes(a, ends, smooth), ends


def is_smoothing_window(window: object) -> bool:
    """Whether ``window`` is a window :func:`smooth_episodes` takes: 0 or 1 (none) or an odd integer > 1."""
    return isinstance(window, int) and not isinstance(window, bool) and window >= 0 and (window <= 1 or window % 2 == 1)


def smooth_episodes(x: np.ndarray, ends: np.ndarray, window: int) -> np.ndarray:
    """``x`` (N, F) with each episode's rows replaced by their centred moving average over ``window`` rows.

    The window never crosses an episode boundary: near an episode's first and last rows it shrinks
    symmetrically (row t of an episode of L rows averages ``min(h, t, L - 1 - t)`` rows either side, ``h =
    window // 2``), so the first and last rows are kept and a constant stretch stays constant. ``window`` <= 1
    returns ``x`` unchanged.
    """
    h = int(window) // 2
    if h <= 0:
        return x
    out = np.empty_like(x)
    begin = 0
    for end in ends.tolist():
        seg = x[begin:end]
        length = seg.shape[0]
        c = np.concatenate([np.zeros((1, seg.shape[1])), np.cumsum(seg, axis=0)])
        t = np.arange(length)
        r = np.minimum(h, np.minimum(t, length - 1 - t))
        out[begin:end] = (c[t + r + 1] - c[t - r]) / (2 * r + 1)[:, None]
        begin = end
    return out


def is_idle_window(window: object) -> bool:
    """Whether ``window`` is a window :func:`active_frames` takes: 0 (no filter) or an integer >= 2."""
    return isinstance(window, int) and not isinstance(window, bool) and (window == 0 or window >= 2)


def active_frames(
    actions: np.ndarray,
    ends: np.ndarray,
    window: int,
    *,
    move_m: float,
    turn_rad: float,
    fingers: float,
    keep: int,
) -> np.ndarray:
    """(N,) bool: the frames of a demonstration set that are *not* inside a pause of the demonstrator.

    The actions follow the SDK's convention ``[dp (3) m, dr (3) rad, fingers (F)]``. Frame t starts a pause
    when, over the ``window`` frames t .. t + window - 1 of its episode, the commanded wrist moves less than
    ``move_m`` (the norm of the summed dp: tracker jitter, a difference of successive estimates, cancels in
    the sum) and turns less than ``turn_rad`` (the norm of the summed dr), and the mean finger command of
    those frames differs from the mean of the ``window`` frames before t by less than ``fingers`` times the
    range of that finger dimension over the whole set, in every dimension. Of each run of consecutive
    pause-starting frames the first ``keep`` are kept (the state a pause starts in still teaches "wait here");
    the rest are dropped. Frames with fewer than ``window`` frames left in their episode are always kept, so
    an episode's last frames (the finish) stay. ``window`` 0 keeps everything.
    """
    n = actions.shape[0]
    mask = np.ones(n, dtype=bool)
    if window == 0 or n == 0:
        return mask
    f = actions[:, 6:]
    span = np.ptp(f, axis=0) if f.shape[1] else np.zeros(0)
    tol = fingers * np.where(span > 0, span, np.inf)
    begin = 0
    for end in ends.tolist():
        a = actions[begin:end]
        length = a.shape[0]
        c = np.concatenate([np.zeros((1, a.shape[1])), np.cumsum(a, axis=0)])
        run = 0
        for t in range(length):
            still = False
            if t + window <= length:
                ahead = c[t + window] - c[t]
                lo = max(0, t - window)
                prev = (c[t] - c[lo]) / (t - lo) if t > lo else a[0]
                df = np.abs(ahead[6:] / window - prev[6:])
                still = (
                    float(np.linalg.norm(ahead[:3])) < move_m
                    and float(np.linalg.norm(ahead[3:6])) < turn_rad
                    and bool(np.all(df < tol))
                )
            run = run + 1 if still else 0
            if run > keep:
                mask[begin + t] = False
        begin = end
    return mask


def episode_starts(ends: np.ndarray, n: int) -> np.ndarray:
    """For every sample index, the index of the first sample of its episode, (N,)."""
    starts = np.concatenate([[0], ends[:-1]])
    return np.repeat(starts, np.diff(np.concatenate([[0], ends])))[:n]


def history_windows(x: np.ndarray, ends: np.ndarray, horizon: int) -> np.ndarray:
    """(N, horizon, F): for each index t, x[t-horizon+1 .. t], repeating the episode's first row before its start."""
    n = x.shape[0]
    start = episode_starts(ends, n)
    idx = np.arange(n)[:, None] + np.arange(-horizon + 1, 1)[None, :]
    idx = np.maximum(idx, start[:, None])
    return x[idx]


def future_windows(x: np.ndarray, ends: np.ndarray, horizon: int) -> np.ndarray:
    """(N, horizon, F): for each index t, x[t .. t+horizon-1], repeating the episode's last row past its end."""
    n = x.shape[0]
    start = episode_starts(ends, n)
    ep_end = np.repeat(ends, np.diff(np.concatenate([[0], ends])))[:n]
    del start
    idx = np.arange(n)[:, None] + np.arange(horizon)[None, :]
    idx = np.minimum(idx, ep_end[:, None] - 1)
    return x[idx]
