"""How much of the human's action survives a blend: ``human_influence``, the mean of ∂a_s/∂a_h per component.

γ is the agent's *nominal* share. For :class:`~dexshare.blend.LinearBlender` the human's influence on the
shared action is exactly 1 − γ in every component. For :class:`~dexshare.blend.DiffusionBlender` it depends on
the agent: denoising pulls the forward-diffused human action towards the agent's distribution p(a | s), and
the narrower that distribution is compared with the noise level at step k, the less of a_h survives (an ideal
denoiser returns roughly the posterior mean, a precision-weighted average of the prior and x_k). This module
measures it, so that a γ can be chosen for the share the operator should keep.

The estimate is a central difference with common random numbers: for every state s_i and component d,
``(blend(a_i + δ_d e_d) − blend(a_i − δ_d e_d))_d / (2 δ_d)`` with the *same* noise draws on both sides,
averaged over states and draws. Each state is blended as the first of an episode (``blender.reset()`` before
it; an agent with a state history sees the state repeated).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.blend.base import Blender
from dexshare.errors import InvalidFieldError, ShapeMismatchError


def default_delta(blender: Blender, action_dim: int) -> np.ndarray:
    """(D,) perturbation: 0.2 of the agent's action normaliser half-range, or 1e-3 without an agent."""
    agent: Any = getattr(blender, "agent", None)
    norm = getattr(agent, "action_norm", None)
    if norm is not None:
        return 0.2 * np.asarray(norm.scale, dtype=np.float64)
    return np.full(action_dim, 1e-3)


def human_influence(
    blender: Blender,
    states: np.ndarray,
    actions: np.ndarray,
    gamma: float,
    *,
    delta: float | np.ndarray | None = None,
    draws: int = 5,
    seed: int = 0,
    components: int | None = None,
) -> np.ndarray:
    """Mean ∂a_s/∂a_h of each action component at ``gamma`` (1 − γ for linear blending); see the module docstring.

    Args:
        blender: any :class:`Blender`.
        states: (N, S) states (e.g. a dataset's ``observation.state``).
        actions: (N, D) human actions at those states, around which the derivative is taken.
        gamma: the control ratio.
        delta: perturbation per component: a scalar or (D,) [action units]; default :func:`default_delta`.
        draws: noise draws per state (the same draws on both sides of the difference).
        seed: seeds the draws.
        components: only the first C components (e.g. 6: the wrist motion); ``None``: all D.

    Returns:
        (C,) the mean derivative of each shared-action component with respect to the same human component.

    """
    s = np.asarray(states, dtype=np.float64)
    a = np.asarray(actions, dtype=np.float64)
    if s.ndim != 2 or a.ndim != 2 or s.shape[0] != a.shape[0] or s.shape[0] == 0:
        raise ShapeMismatchError(
            f"states {s.shape} / actions", a.shape, ["states (N, S) and actions (N, D) with the same N >= 1"]
        )
    if not isinstance(draws, int) or isinstance(draws, bool) or draws < 1:
        raise InvalidFieldError("draws", draws, "an integer >= 1")
    D = a.shape[1]
    d = default_delta(blender, D) if delta is None else np.broadcast_to(np.asarray(delta, dtype=np.float64), (D,))
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise InvalidFieldError("delta", delta, "a positive perturbation per action component")
    C = D if components is None else components
    if isinstance(C, bool) or not isinstance(C, int) or not 1 <= C <= D:
        raise InvalidFieldError("components", components, f"None or an integer in 1..{D}")
    total = np.zeros(C)
    for i in range(s.shape[0]):
        for j in range(C):
            e = np.zeros(D)
            e[j] = d[j]
            for r in range(draws):
                out = []
                for sign in (1.0, -1.0):
                    blender.reset()
                    res = blender.blend(a[i] + sign * e, s[i], gamma, rng=np.random.default_rng([seed, i, j, r]))
                    out.append(float(np.asarray(res.action)[j]))
                total[j] += (out[0] - out[1]) / (2.0 * d[j])
    return total / (s.shape[0] * draws)


def share_table(
    blender: Blender, states: np.ndarray, actions: np.ndarray, *, components: int = 6, draws: int = 1, seed: int = 0
) -> np.ndarray:
    """(K + 1,) the human's share at every k of a :class:`~dexshare.blend.DiffusionBlender` (k = γ K mapping).

    The share at k is the mean :func:`human_influence` of the first ``components`` action components (the wrist
    motion by default) at γ = k / K, made non-increasing in k and clipped to [0, 1]; it is 1 at k = 0 and 0 at
    k = K exactly. Give it to ``DiffusionBlender(agent, share_table=...)`` to blend by share.
    """
    from dexshare.blend.blenders import DiffusionBlender

    if not isinstance(blender, DiffusionBlender) or blender.share_table is not None:
        raise InvalidFieldError("blender", type(blender).__name__, "a DiffusionBlender without a share_table")
    K = blender.steps
    table = np.empty(K + 1)
    table[0], table[K] = 1.0, 0.0
    for k in range(1, K):
        inf = human_influence(blender, states, actions, k / K, draws=draws, seed=seed, components=components)
        table[k] = float(np.mean(inf))
    table = np.minimum.accumulate(np.clip(table, 0.0, 1.0))
    table[K] = 0.0
    return table
