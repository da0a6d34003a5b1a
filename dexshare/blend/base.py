"""The :class:`Blender` ABC and its result: a human action and a state in, the executed action out.

Convention: γ is the **agent's share**, γ = 0 the human alone, γ = 1 full autonomy. (The method's linear
equation writes the human's weight as γ; dexshare uses γ as the agent's share everywhere, so that linear
blending a_s = (1 − γ) a_h + γ a_r and diffusion blending with k = round(γ K) denoising steps agree:
more γ, more agent.)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dexshare.agents._arrays import RngLike, as_batch
from dexshare.errors import InvalidGammaError, ShapeMismatchError


@dataclass(frozen=True)
class BlendResult:
    """The executed (shared) action of one :meth:`Blender.blend` call.

    Attributes:
        action: (D,) or (B, D), the same shape as the human action given.
        gamma: the control ratio used: a float, or (B,) for per-row ratios. For diffusion blending it is
            the *effective* ratio k / K (the requested one is ``info["gamma_requested"]``).
        info: facts about the call, e.g. ``k`` (diffusion steps) or ``human_out_of_range`` (rows whose
            human action left the diffusion sampler's clip box, which its x0 clipping pulls back).

    """

    action: np.ndarray
    gamma: float | np.ndarray
    info: dict[str, Any] = field(default_factory=dict)


def check_gamma(gamma: Any, batch: int) -> float | np.ndarray:
    """γ as a float in [0, 1], or a (B,) array of them; never clipped (raises :class:`InvalidGammaError`)."""
    if isinstance(gamma, bool):
        raise InvalidGammaError(gamma)
    try:
        g = np.asarray(gamma, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidGammaError(gamma) from None
    if g.ndim == 0:
        if not (np.isfinite(g) and 0.0 <= g <= 1.0):
            raise InvalidGammaError(gamma)
        return float(g)
    if g.shape != (batch,):
        raise InvalidGammaError(
            f"array of shape {g.shape}", expected=f"a float in [0, 1] or a ({batch},) array of them (one per row)"
        )
    if not (np.all(np.isfinite(g)) and np.all((g >= 0.0) & (g <= 1.0))):
        raise InvalidGammaError(gamma)
    return g


class Blender(ABC):
    """Mixes a human action with an agent's action for the current state.

    ``blend(a_h, state, gamma, rng=...)`` accepts a single action (D,) with a state (S,) or a batch (B, D)
    with (B, S); it validates shapes, finiteness and γ (raising named errors, never clipping), and returns a
    :class:`BlendResult` of the input's shape. Subclasses implement :meth:`_blend` on (B, D) arrays.
    """

    name: str = ""

    @property
    @abstractmethod
    def action_dim(self) -> int | None:
        """D, or ``None`` where any dimension is accepted."""

    @abstractmethod
    def _blend(self, a_h: np.ndarray, state: Any, gamma: float | np.ndarray, rng: RngLike, single: bool) -> BlendResult:
        """Blend validated (B, D) human actions; ``state`` is as given (the agent validates it)."""

    def blend(self, a_h: Any, state: Any, gamma: Any, *, rng: RngLike = None) -> BlendResult:
        """The shared action for human action(s) ``a_h`` in ``state`` at control ratio ``gamma``.

        Args:
            a_h: (D,) or (B, D) human action(s), in the action space's units.
            state: (S,) or (B, S) (the agent's state input; see the agent for history inputs).
            gamma: the agent's share in [0, 1]: a float, or (B,) one per row.
            rng: numpy Generator or int seed for stochastic blenders; ``None`` the blender's own stream.

        """
        arr = np.asarray(a_h) if not isinstance(a_h, np.ndarray) else a_h
        single = arr.ndim == 1
        D = self.action_dim
        if D is None:
            if arr.ndim not in (1, 2) or arr.shape[-1] == 0:
                raise ShapeMismatchError("a_h", arr.shape, ["(D,)", "(B, D)"])
            D = arr.shape[-1]
        x = as_batch("a_h", a_h, D)
        g = check_gamma(gamma, x.shape[0])
        return self._blend(x, state, g, rng, single)

    def reset(self) -> None:
        """Forget per-episode memory (agents with a history); blenders themselves keep none."""
        return None

    @staticmethod
    def _shape_out(action: np.ndarray, single: bool) -> np.ndarray:
        return action[0] if single else action
