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
