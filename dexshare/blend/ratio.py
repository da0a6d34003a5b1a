"""Control-ratio policies: how γ (the agent's share) is chosen at every step.

- :class:`FixedRatio`: a constant γ.
- :class:`ManualRatio`: γ set by hand at run time (``set`` is thread-safe, e.g. from a UI or key thread).
- :class:`AdaptiveRatio`: γ = ½ (1 + cos θ), θ the angle between the previous human action and the previous
  shared (executed) action, with exponential smoothing and bounds.

Every policy has ``gamma`` (the ratio to use for the next blend), ``update(a_h, a_s)`` (after a step, with
the human and shared actions of that step) returning a :class:`RatioUpdate`, ``reset()`` (the start of an
episode) and ``end_episode(success)``. :class:`~dexshare.blend.schedule.OutcomeSchedule` chooses γ per episode
from the outcomes of the episodes before.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dexshare.agents._arrays import as_batch
from dexshare.blend.base import check_gamma
from dexshare.errors import InvalidFieldError, InvalidGammaError, ShapeMismatchError


@dataclass(frozen=True)
class RatioUpdate:
    """The outcome of :meth:`ControlRatio.update`.

    Attributes:
        gamma: the ratio for the next step.
        info: e.g. ``theta`` [rad], ``gamma_raw`` (before smoothing and bounds), ``bounded`` (a bound was
            active), ``undefined`` (an action was zero in the selected components, so θ is undefined and γ
            was kept).

    """

    gamma: float
    info: dict[str, Any] = field(default_factory=dict)


class ControlRatio(ABC):
    """A control-ratio policy; γ is the agent's share (0 = human alone, 1 = full autonomy)."""

    @property
    @abstractmethod
    def gamma(self) -> float:
        """The ratio to use for the next blend."""

    def update(self, a_h: Any, a_s: Any) -> RatioUpdate:
        """Tell the policy the human action and the shared action of the step just executed."""
        return RatioUpdate(self.gamma)

    def reset(self) -> None:
        """Start of an episode."""
        return None

    def end_episode(self, success: bool) -> None:
        """End of an episode, with its outcome (a policy that learns from outcomes records it)."""
        return None


class FixedRatio(ControlRatio):
    """A constant γ in [0, 1]."""

    def __init__(self, gamma: float) -> None:
        self._gamma = float(check_gamma(gamma, 1))

    @property
    def gamma(self) -> float:
        """The fixed ratio."""
        return self._gamma


class ManualRatio(ControlRatio):
    """γ set by hand at run time; :meth:`set` and :attr:`gamma` may be called from different threads."""

    def __init__(self, gamma: float = 0.0) -> None:
        self._lock = threading.Lock()
        self._gamma = float(check_gamma(gamma, 1))

    @property
    def gamma(self) -> float:
        """The ratio last set."""
        with self._lock:
            return self._gamma

    def set(self, gamma: float) -> None:
        """Set γ in [0, 1] (out of range raises :class:`InvalidGammaError`, nothing is clipped)."""
        g = float(check_gamma(gamma, 1))
        with self._lock:
            self._gamma = g

    def nudge(self, delta: float) -> float:
        """Add ``delta`` to γ atomically and return the new value; it must stay within [0, 1]."""
        with self._lock:
            g = self._gamma + float(delta)
            if not 0.0 <= g <= 1.0:
                raise InvalidGammaError(g, expected=f"gamma + delta within [0, 1] (gamma is {self._gamma})")
            self._gamma = g
            return g


class AdaptiveRatio(ControlRatio):
    """γ = ½ (1 + cos θ) from the angle θ between the previous human and shared actions.

    Which components enter the angle: both actions are divided by ``scale`` (per component, e.g. the agent's
    action normaliser half-range, so that metres, radians and finger joints weigh comparably) and restricted
    to ``components`` (indices; default all). With the hand action layout
    ``[dp (3), dr (3), q_fingers (16)]``, :meth:`for_hand` uses the delta pose and the fingers, each part
    scaled to unit norm contribution by ``scale``. If the human and the assistant push the same way, θ = 0 and
    γ → 1 (more autonomy); if they disagree, θ → π and γ → 0 (the human takes over).

    Smoothing and bounds: γ_t = clip(α γ_{t−1} + (1 − α) ½(1 + cos θ), lo, hi), with α = ``smoothing``; when
    a bound is active ``RatioUpdate.info["bounded"]`` says so. If either action is (numerically) zero in the
    selected components θ is undefined: γ is kept and ``info["undefined"]`` is True.

    Args:
        initial: γ before the first update (and after reset).
        smoothing: α in [0, 1): 0 = no smoothing.
        bounds: (lo, hi) with 0 <= lo <= hi <= 1.
        components: indices of the action components that enter the angle (default: all).
        scale: (D,) positive per-component scale; default ones.

    """

    def __init__(
        self,
        initial: float = 0.5,
        *,
        smoothing: float = 0.5,
        bounds: tuple[float, float] = (0.0, 1.0),
        components: Any = None,
        scale: Any = None,
        eps: float = 1e-9,
    ) -> None:
        if not (isinstance(smoothing, (int, float)) and 0.0 <= smoothing < 1.0):
            raise InvalidFieldError("smoothing", smoothing, "a number in [0, 1)")
        lo, hi = (float(b) for b in bounds)
        if not (0.0 <= lo <= hi <= 1.0):
            raise InvalidFieldError("bounds", bounds, "(lo, hi) with 0 <= lo <= hi <= 1")
        g0 = float(check_gamma(initial, 1))
        if not lo <= g0 <= hi:
            raise InvalidFieldError("initial", initial, f"a ratio within the bounds [{lo}, {hi}]")
        self.initial, self.smoothing, self.bounds, self.eps = g0, float(smoothing), (lo, hi), float(eps)
        self.components = None if components is None else np.asarray(components, dtype=np.int64)
        self.scale = None if scale is None else np.asarray(scale, dtype=np.float64)
        if self.scale is not None and (self.scale.ndim != 1 or not np.all(self.scale > 0)):
            raise InvalidFieldError("scale", scale, "a (D,) array of positive numbers")
        self._gamma = g0
        self._lock = threading.Lock()

    @classmethod
    def for_hand(cls, scale: Any = None, **kwargs: Any) -> AdaptiveRatio:
        """For the 22-D hand action: the angle over all of [dp, dr, q_fingers], each scaled by ``scale``.

        The default scale is 1 cm for dp, 0.05 rad for dr and 0.5 rad for the fingers (a typical step of
        each), so that no part dominates the angle by its units alone.
        """
        if scale is None:
            scale = np.concatenate([np.full(3, 0.01), np.full(3, 0.05), np.full(16, 0.5)])
        return cls(scale=scale, **kwargs)

    @property
    def gamma(self) -> float:
        """The ratio for the next blend."""
        with self._lock:
            return self._gamma

    def reset(self) -> None:
        """Back to ``initial``."""
        with self._lock:
            self._gamma = self.initial

    def theta(self, a_h: Any, a_s: Any) -> float:
        """The angle [rad] between the selected, scaled components of two actions (D,); NaN if undefined."""
        h = as_batch("a_h", a_h, np.shape(a_h)[-1] if np.ndim(a_h) else 0)
        s = as_batch("a_s", a_s, h.shape[1])
        if h.shape[0] != 1 or s.shape[0] != 1:
            raise ShapeMismatchError("a_h / a_s", h.shape, ["(D,) single actions"])
        if self.scale is not None:
            if self.scale.shape[0] != h.shape[1]:
                raise ShapeMismatchError("a_h", h.shape, [f"({self.scale.shape[0]},) (the length of scale)"])
            h, s = h / self.scale, s / self.scale
        if self.components is not None:
            if self.components.size == 0 or self.components.max() >= h.shape[1] or self.components.min() < 0:
                raise ShapeMismatchError("a_h", h.shape, [f"(D,) with D > {int(self.components.max())} (components)"])
            h, s = h[:, self.components], s[:, self.components]
        nh, ns = float(np.linalg.norm(h)), float(np.linalg.norm(s))
        if nh < self.eps or ns < self.eps:
            return float("nan")
        c = float(np.clip(np.sum(h * s) / (nh * ns), -1.0, 1.0))  # rounding only: |cos| <= 1 mathematically
        return float(np.arccos(c))

    def update(self, a_h: Any, a_s: Any) -> RatioUpdate:
        """Update γ from the human and shared actions of the step just executed."""
        th = self.theta(a_h, a_s)
        with self._lock:
            if np.isnan(th):
                return RatioUpdate(self._gamma, {"theta": th, "undefined": True, "bounded": False})
            raw = 0.5 * (1.0 + np.cos(th))
            g = self.smoothing * self._gamma + (1.0 - self.smoothing) * raw
            lo, hi = self.bounds
            bounded = not lo <= g <= hi
            self._gamma = float(min(max(g, lo), hi))
            return RatioUpdate(
                self._gamma, {"theta": th, "gamma_raw": float(raw), "undefined": False, "bounded": bounded}
            )
