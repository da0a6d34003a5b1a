"""Success-rate statistics of seeded episodes: the Wilson interval of a rate, the paired difference of two arms.

Two arms are *paired* when they ran on the same seeds in the same order: the difference of their success rates
is then the mean of the per-seed differences, and its interval comes from their spread (a normal approximation),
which is narrower than the difference of two independent intervals. Numpy and the standard library only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError

__all__ = ["Z95", "paired_difference", "wilson_interval"]

Z95 = 1.959964
"""The two-sided 95 % quantile of the standard normal."""


def wilson_interval(wins: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (95 % by default) of a success rate ``wins / n`` (``(0, 1)`` for ``n = 0``)."""
    if n <= 0:
        return (0.0, 1.0)
    p = wins / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def paired_difference(a: Sequence[bool] | np.ndarray, b: Sequence[bool] | np.ndarray) -> dict[str, Any]:
    """``{"diff": mean(a − b), "ci95": [lo, hi]}`` of two arms' per-seed outcomes, paired by position.

    ``a`` and ``b`` are success flags (or numbers) of the same seeds in the same order; the interval is
    ``diff ± 1.96 · sd(a − b) / √n`` (``[diff, diff]`` for one seed). Raises
    :class:`~dexshare.errors.InvalidFieldError` when the lengths differ or are 0: the arms are then not paired.
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or x.size == 0:
        raise InvalidFieldError("outcomes", (x.shape, y.shape), "two equal-length, non-empty outcome sequences")
    d = x - y
    m = float(d.mean())
    se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else 0.0
    return {"diff": round(m, 4), "ci95": [round(m - Z95 * se, 4), round(m + Z95 * se, 4)]}
