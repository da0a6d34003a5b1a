"""Min-max normalisation to [-1, 1], fitted on the data and saved with the model."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dexshare.errors import CheckpointMismatchError, ShapeMismatchError


@dataclass(frozen=True, eq=False)
class MinMaxNormalizer:
    """Maps each dimension of x linearly from [lo, hi] (the fitted data range) to [-1, 1].

    A dimension that is constant in the data (``fit`` stores it as ``lo == hi`` = v) normalises as ``x - v`` (so
    v maps to 0, nothing is divided by zero) and *decodes to v exactly*, whatever the normalised value: a model's
    residue on a dimension the data never moved (e.g. a roll that is always 0) cannot become a command. Values
    of the other dimensions outside the fitted range map outside [-1, 1]; nothing here clips (the diffusion
    sampler's x0 clipping is reported by the blenders).

    Attributes:
        lo: (F,) the per-dimension minimum of the data.
        hi: (F,) the per-dimension maximum of the data.

    """

    lo: np.ndarray
    hi: np.ndarray
    _scale: np.ndarray = field(init=False, repr=False)
    _centre: np.ndarray = field(init=False, repr=False)
    _flat: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lo = np.asarray(self.lo, dtype=np.float64)
        hi = np.asarray(self.hi, dtype=np.float64)
        if lo.ndim != 1 or lo.shape != hi.shape or not np.all(hi >= lo):
            raise ShapeMismatchError("normaliser lo/hi", lo.shape, ["two (F,) arrays with hi >= lo"])
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        flat = hi == lo
        object.__setattr__(self, "_flat", flat)
        object.__setattr__(self, "_scale", np.where(flat, 1.0, (hi - lo) / 2.0))
        object.__setattr__(self, "_centre", np.where(flat, lo, (hi + lo) / 2.0))

    @classmethod
    def fit(cls, x: np.ndarray, eps: float = 1e-8, min_half_range: float = 0.0) -> MinMaxNormalizer:
        """Fit on data ``x`` (N, F).

        With ``min_half_range`` = 0 a dimension whose range is below ``eps`` is constant (``lo = hi`` = its mean,
        decoded exactly). With ``min_half_range`` > 0 every dimension's range is widened about its centre to at
        least ``centre ± min_half_range`` (no dimension is constant then): for inputs, where a dimension that
        barely varies in the data must not turn a small deviation at run time into a huge normalised value.
        """
        x = np.asarray(x, dtype=np.float64)
        lo, hi = x.min(axis=0), x.max(axis=0)
        if min_half_range > 0:
            centre, half = (hi + lo) / 2.0, np.maximum((hi - lo) / 2.0, float(min_half_range))
            return cls(centre - half, centre + half)
        flat = (hi - lo) < eps
        mean = x.mean(axis=0)
        return cls(np.where(flat, mean, lo), np.where(flat, mean, hi))

    @property
    def dim(self) -> int:
        """F, the number of dimensions."""
        return int(self.lo.shape[0])

    @property
    def constant(self) -> np.ndarray:
        """(F,) bool: the dimensions that were constant in the data (they decode to their value exactly)."""
        return self._flat.copy()

    @property
    def scale(self) -> np.ndarray:
        """(F,) half the fitted range (1 for a constant dimension): normalised = (x - centre) / scale."""
        return self._scale.copy()

    @property
    def centre(self) -> np.ndarray:
        """(F,) the middle of the fitted range."""
        return self._centre.copy()

    def normalize(self, x: np.ndarray) -> np.ndarray:
        """Normalised x (..., F): the fitted range maps to [-1, 1]."""
        return (np.asarray(x, dtype=np.float64) - self._centre) / self._scale

    def unnormalize(self, y: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`normalize`; a constant dimension decodes to its constant whatever ``y`` holds."""
        x = np.asarray(y, dtype=np.float64) * self._scale + self._centre
        return np.where(self._flat, self._centre, x)

    def tensors(self, prefix: str) -> dict[str, np.ndarray]:
        """The arrays to store in a checkpoint under ``prefix``."""
        return {f"{prefix}.lo": self.lo.copy(), f"{prefix}.hi": self.hi.copy()}

    @classmethod
    def from_tensors(cls, tensors: dict[str, np.ndarray], prefix: str, dim: int) -> MinMaxNormalizer:
        """Read a normaliser of ``dim`` dimensions back from checkpoint arrays."""
        try:
            lo, hi = tensors[f"{prefix}.lo"], tensors[f"{prefix}.hi"]
        except KeyError:
            raise CheckpointMismatchError(f"missing normaliser tensors {prefix}.lo / {prefix}.hi") from None
        if lo.shape != (dim,) or hi.shape != (dim,):
            raise CheckpointMismatchError(f"normaliser {prefix} has shape {lo.shape}; the config says ({dim},)")
        return cls(lo.astype(np.float64), hi.astype(np.float64))
