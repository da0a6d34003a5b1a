"""An agent's action box: validation, clipping, and its checkpoint tensors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import CheckpointMismatchError, InvalidFieldError, ShapeMismatchError

BOUNDS_LOW = "bounds.action.low"
BOUNDS_HIGH = "bounds.action.high"

Box = tuple[np.ndarray, np.ndarray]


def check_action_bounds(bounds: Any, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` as two finite float64 (D,) arrays with low <= high (copies), or a named error.

    Raises:
        ShapeMismatchError: not a pair of (D,) arrays.
        InvalidFieldError: a non-finite value, or a low above its high.

    """
    try:
        low, high = (np.array(b, dtype=np.float64) for b in bounds)
    except (TypeError, ValueError):
        raise ShapeMismatchError("action_bounds", (), [f"(low ({dim},), high ({dim},))"]) from None
    if low.shape != (dim,) or high.shape != (dim,):
        raise ShapeMismatchError("action_bounds", low.shape, [f"(low ({dim},), high ({dim},))"])
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise InvalidFieldError("action_bounds", (low.tolist(), high.tolist()), "finite numbers")
    if np.any(low > high):
        bad = np.flatnonzero(low > high).tolist()
        raise InvalidFieldError("action_bounds", (low.tolist(), high.tolist()), f"low <= high (not in dims {bad})")
    low.setflags(write=False)
    high.setflags(write=False)
    return low, high


def out_of_bounds_fraction(actions: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]) -> float:
    """The fraction of the rows of ``actions`` (N, D) with a component outside the box (1e-9 tolerance)."""
    low, high = bounds
    return float(np.mean(np.any((actions < low - 1e-9) | (actions > high + 1e-9), axis=1)))


def clip_to_box(actions: np.ndarray, bounds: Box | None) -> np.ndarray:
    """``actions`` (..., D) clipped to ``bounds`` (float64, exact); returned as given where ``bounds`` is None."""
    if bounds is None:
        return actions
    low, high = bounds
    return np.minimum(np.maximum(np.asarray(actions, dtype=np.float64), low), high)


def box_tensors(bounds: Box | None) -> dict[str, np.ndarray]:
    """The checkpoint arrays of a box (none without one)."""
    if bounds is None:
        return {}
    return {BOUNDS_LOW: bounds[0].copy(), BOUNDS_HIGH: bounds[1].copy()}


def read_box(tensors: dict[str, np.ndarray], dim: int, path: str | Path) -> Box | None:
    """The box stored in checkpoint arrays, or None where none is stored.

    Raises:
        CheckpointMismatchError: only one of the two arrays is stored, or they are not a valid (D,) box.

    """
    has_low, has_high = BOUNDS_LOW in tensors, BOUNDS_HIGH in tensors
    if has_low != has_high:
        raise CheckpointMismatchError(f"only one of {BOUNDS_LOW} / {BOUNDS_HIGH} is stored", path=str(path))
    if not has_low:
        return None
    try:
        return check_action_bounds((tensors[BOUNDS_LOW], tensors[BOUNDS_HIGH]), dim)
    except (ShapeMismatchError, InvalidFieldError) as exc:
        raise CheckpointMismatchError(f"stored action box is invalid: {exc}", path=str(path)) from None
