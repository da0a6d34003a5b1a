"""The blenders: identity (human only), linear, diffusion (partial forward diffusion + denoising), confidence.

The confidence blender is diffusion blending at a share that reads the agent's confidence and the human's
distance from it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.agents._arrays import RngLike, as_generator
from dexshare.agents.base import Agent
from dexshare.agents.diffusion import Backend
from dexshare.blend.base import Blender, BlendResult
from dexshare.errors import IncompatibleAgentError, InvalidFieldError, ShapeMismatchError, UnknownBlenderError
from dexshare.registry import Registry

BLENDERS: Registry[type[Blender]] = Registry("blender", UnknownBlenderError)

SUPPORT_RADIUS = 0.5
"""The default R of :class:`ConfidenceBlender`'s support gate [normalised state units, RMS]."""
SUPPORT_EPISODES = 3
"""The default m of :class:`ConfidenceBlender`'s support gate: demonstrations that must have passed near a state."""


@BLENDERS.decorator("identity")
class IdentityBlender(Blender):
    """The human alone (a baseline): returns a copy of ``a_h`` for every γ; γ is validated and reported."""

    name = "identity"

    def __init__(self, action_dim: int | None = None) -> None:
        self._dim = action_dim

    @property
    def action_dim(self) -> int | None:
        """D if given at construction, else any."""
        return self._dim

    def _blend(self, a_h: np.ndarray, state: Any, gamma: Any, rng: RngLike, single: bool) -> BlendResult:
        return BlendResult(self._shape_out(a_h.copy(), single), gamma, {"agent_used": False})


def _check_agent(agent: Any, blender: str) -> Agent:
    if not isinstance(agent, Agent):
        raise IncompatibleAgentError(
            f"{blender} needs a fitted dexshare Agent, got {type(agent).__name__}; valid: DiffusionAgent, "
            "BCAgent, BCRNNAgent (or any Agent subclass)"
        )
    if not agent.fitted:
        raise IncompatibleAgentError(f"{blender} needs a fitted agent: call agent.fit(...) or Agent.load(dir)")
    if getattr(agent.config, "action_horizon", 1) != 1:
        raise IncompatibleAgentError(
            f"{blender} blends single actions; the agent predicts chunks of "
            f"{agent.config.action_horizon} (valid: action_horizon = 1)"  # type: ignore[attr-defined]
        )
    return agent


@BLENDERS.decorator("linear")
class LinearBlender(Blender):
    """a_s = (1 − γ) a_h + γ a_r, with a_r = ``agent.act(state)`` (one sample for a stochastic agent).

    γ = 0 returns a_h bit for bit and γ = 1 returns a_r, without evaluating the other term; rows of a
    per-row γ that are 0 get a_h exactly. The agent is not called at γ = 0 unless it keeps a history
    (``agent.stateful``, e.g. BC-RNN), which must see every state.
    """

    name = "linear"

    def __init__(self, agent: Agent, *, deterministic: bool = False) -> None:
        self.agent = _check_agent(agent, "LinearBlender")
        self.deterministic = deterministic

    @property
    def action_dim(self) -> int | None:
        """D of the agent."""
        return self.agent.action_dim

    def reset(self) -> None:
        """Reset the agent's per-episode memory."""
        self.agent.reset()

    def _blend(self, a_h: np.ndarray, state: Any, gamma: Any, rng: RngLike, single: bool) -> BlendResult:
        g = np.asarray(gamma)
        if g.ndim == 0 and float(g) == 0.0 and not self.agent.stateful:
            x, _ = self.agent.check_state(state)
            if x.shape[0] != a_h.shape[0]:
                raise ShapeMismatchError("state", np.shape(state), [f"a batch of {a_h.shape[0]} matching a_h"])
            return BlendResult(self._shape_out(a_h.copy(), single), float(g), {"agent_used": False})
        # (an agent with a history acts at every step, γ = 0 included, so that its history stays current)
        a_r = np.asarray(self.agent.act(state, rng, deterministic=self.deterministic), dtype=np.float64)
        a_r = a_r.reshape(-1, a_h.shape[1])
        if a_r.shape[0] != a_h.shape[0]:
            raise ShapeMismatchError("state", np.shape(state), [f"a batch of {a_h.shape[0]} matching a_h"])
        if g.ndim == 0:
            gf = float(g)
            out = a_r.copy() if gf == 1.0 else a_h.copy() if gf == 0.0 else (1.0 - gf) * a_h + gf * a_r
        else:
            gc = g[:, None]
            out = np.where(gc == 0.0, a_h, np.where(gc == 1.0, a_r, (1.0 - gc) * a_h + gc * a_r))
        return BlendResult(
            self._shape_out(out, single), gamma, {"agent_used": True, "a_r": self._shape_out(a_r, single)}
        )


@BLENDERS.decorator("diffusion")
class DiffusionBlender(Blender):
    """Diffusion blending: noise the human action part-way, then let the agent denoise it.

    With K the agent's diffusion steps, **k = floor(γ K + 1/2)** (γ K rounded half up; γ = 0.5, K = 50 gives
    k = 25). The human action is normalised with the agent's action normaliser, x0 = n(a_h); then

    - k = 0: a_h is returned exactly (bit for bit, no network call);
    - 0 < k < K: x_k = sqrt(ᾱ_k) x0 + sqrt(1 − ᾱ_k) ε, ε ~ N(0, I) (closed-form forward diffusion with the
      agent's schedule), followed by the k reverse steps k → 0 conditioned on the state;
    - k = K: x_K ~ N(0, I) is drawn without looking at a_h (plain sampling from pure noise), so the output
      is independent of a_h. (With the default schedule ᾱ_K ≈ 0.07, so the forward marginal at K would
      still carry a little of a_h; drawing pure noise is what "full autonomy" means here.)

    The returned ``gamma`` is the effective k / K. ``deterministic=True`` uses DDIM (η = 0) reverse steps, so
    the only randomness left is ε, drawn from ``rng``: with a fixed seed runs are reproducible either way.
    ``info["human_out_of_range"]`` counts rows whose normalised human action lies outside the sampler's clip box
    (:meth:`~dexshare.agents.DiffusionAgent.clip_box`: the agent's action box where it was given one, else the
    demonstrations' range), which the x0 clipping pulls into the box. With an action box, every blended action
    (k > 0) lies within it. ``rng=None`` draws from the agent's own
    generator, which is not thread-safe: give each thread its own ``rng``. With an agent that keeps a state
    history (``obs_horizon`` > 1) give the current state (S,) at every step and call :meth:`reset` at every
    episode start; the state joins the history at k = 0 too.

    ``share_table`` (optional, (K + 1,)): the human's measured share of the blend at every k
    (:func:`~dexshare.blend.influence.share_table`). With it, γ means the agent's share of the *result*: k is the
    step whose human share is nearest 1 − γ, and the returned ``gamma`` is 1 − that share. Without it (the
    method's definition) k = floor(γ K + 1/2), which at mid γ can leave the human much less than 1 − γ
    (:func:`~dexshare.blend.influence.human_influence` measures it).

    ``consensus`` (n, default 1): with n > 1 every row is blended n times (independent noise) and the *medoid* of
    the n results is returned: the one with the least summed distance to the others in the agent's normalised
    action space. It is one of the agent's own samples, never an average of two modes, and a lone outlier
    (a finger command far from the rest) is not chosen. n = 1 is the single blend, bit for bit. ``info`` adds
    ``consensus`` (n) where n > 1.
    """

    name = "diffusion"

    def __init__(
        self,
        agent: Agent,
        *,
        deterministic: bool = False,
        backend: Backend = "numpy",
        share_table: np.ndarray | None = None,
        consensus: int = 1,
    ) -> None:
        from dexshare.agents.diffusion import DiffusionAgent

        if isinstance(consensus, bool) or not isinstance(consensus, int) or consensus < 1:
            raise InvalidFieldError("consensus", consensus, "an integer >= 1 (1: one blend per row)")

        if not isinstance(agent, DiffusionAgent):
            raise IncompatibleAgentError(
                f"DiffusionBlender needs a DiffusionAgent, got {type(agent).__name__}; valid: DiffusionAgent "
                "(use LinearBlender for other agents)"
            )
        self.agent: DiffusionAgent = _check_agent(agent, "DiffusionBlender")  # type: ignore[assignment]
        self.deterministic = deterministic
        self.backend = backend
        self.consensus = consensus
        self.share_table: np.ndarray | None = None
        if share_table is not None:
            table = np.asarray(share_table, dtype=np.float64)
            K = self.agent.steps
            ok = table.shape == (K + 1,) and np.all(np.isfinite(table)) and np.all(np.diff(table) <= 1e-12)
            if not ok or table[0] != 1.0 or table[-1] != 0.0:
                raise InvalidFieldError(
                    "share_table", table.shape, f"({K + 1},) non-increasing from 1 at k = 0 to 0 at k = {K}"
                )
            self.share_table = table

    @property
    def action_dim(self) -> int | None:
        """D of the agent."""
        return self.agent.action_dim

    @property
    def steps(self) -> int:
        """K, the agent's diffusion steps."""
        return self.agent.steps

    def k_of(self, gamma: float | np.ndarray) -> int | np.ndarray:
        """The number of denoising steps for γ.

        floor(γ K + 1/2), or, with a ``share_table``, the k whose measured human share is nearest 1 − γ
        (γ = 0 gives 0 and γ = 1 gives K either way).
        """
        g = np.asarray(gamma, dtype=np.float64)
        if self.share_table is None:
            k = np.floor(g * self.steps + 0.5).astype(np.int64)
        else:
            dist = np.abs(self.share_table[None, :] - (1.0 - g.reshape(-1, 1)))
            k = np.argmin(dist, axis=1).astype(np.int64).reshape(g.shape)  # first (smallest) k of a tie
            k = np.where(g == 1.0, self.steps, np.where(g == 0.0, 0, k))
        return int(k) if k.ndim == 0 else k

    def effective_gamma(self, k: int | np.ndarray) -> float | np.ndarray:
        """The agent's share of the blend at k: k / K, or 1 minus the measured human share with a ``share_table``."""
        g = np.asarray(k) / self.steps if self.share_table is None else 1.0 - self.share_table[np.asarray(k)]
        return float(g) if np.ndim(g) == 0 else np.asarray(g, dtype=np.float64)

    def reset(self) -> None:
        """Reset the agent's state history (an agent with ``obs_horizon`` > 1); call at every episode start."""
        self.agent.reset()

    def _condition(self, state: Any, batch: int) -> np.ndarray:
        """The validated (B, C) unnormalised condition of ``state``; the state joins the agent's history."""
        agent = self.agent
        # the current state joins the agent's history at every step, k = 0 included, so that it stays current
        cond, _ = agent.check_state(agent.observe(state))
        if cond.shape[0] != batch:
            raise ShapeMismatchError("state", np.shape(state), [f"a batch of {batch} matching a_h"])
        return cond

    def _blend(self, a_h: np.ndarray, state: Any, gamma: Any, rng: RngLike, single: bool) -> BlendResult:
        cond = self._condition(state, a_h.shape[0])
        return self._blend_cond(a_h, cond, gamma, as_generator(rng, self.agent._rng), single)

    def _blend_cond(
        self, a_h: np.ndarray, cond: np.ndarray, gamma: Any, gen: np.random.Generator, single: bool
    ) -> BlendResult:
        """The diffusion blend of validated (B, D) ``a_h`` given the (B, C) unnormalised condition."""
        n = self.consensus
        if n == 1:
            return self._blend_once(a_h, cond, gamma, gen, single)
        k = self.k_of(gamma)
        if int(np.max(k)) == 0:
            return self._blend_once(a_h, cond, gamma, gen, single)
        B = a_h.shape[0]
        g = gamma if isinstance(gamma, float) else np.repeat(np.asarray(gamma, dtype=np.float64), n)
        res = self._blend_once(np.repeat(a_h, n, axis=0), np.repeat(cond, n, axis=0), g, gen, False)
        x = self.agent.normalize_x(res.action).reshape(B, n, -1)
        spread = np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=-1).sum(axis=2)  # (B, n)
        pick = np.argmin(spread, axis=1)
        out = res.action.reshape(B, n, -1)[np.arange(B), pick]
        rows_out = res.info["human_out_of_range"] // n  # every row was repeated n times
        info = res.info | {"k": k, "gamma_requested": gamma, "human_out_of_range": rows_out, "consensus": n}
        return BlendResult(self._shape_out(out, single), self.effective_gamma(k), info)

    def _blend_once(
        self, a_h: np.ndarray, cond: np.ndarray, gamma: Any, gen: np.random.Generator, single: bool
    ) -> BlendResult:
        """One diffusion blend of every row of validated (B, D) ``a_h`` given the (B, C) condition."""
        agent = self.agent
        B = a_h.shape[0]
        K = self.steps
        k = self.k_of(gamma)
        per_row = not isinstance(gamma, float)
        info: dict[str, Any] = {"k": k, "K": K, "gamma_requested": gamma}
        k_max = int(np.max(k))
        if k_max == 0:
            info["human_out_of_range"] = 0
            return BlendResult(self._shape_out(a_h.copy(), single), 0.0 if not per_row else np.zeros(B), info)
        x0 = agent.normalize_x(a_h)
        box_lo, box_hi = agent.clip_box()
        info["human_out_of_range"] = int(np.count_nonzero(((x0 < box_lo) | (x0 > box_hi)).any(axis=1)))
        # one draw for everything: noise[0] the forward-diffusion noise, noise[1:] the DDPM steps' z
        noise = gen.standard_normal((k_max if self.deterministic else k_max + 1, B, x0.shape[1]))
        eps = noise[0]
        if not per_row:
            x_k = eps.copy() if k == K else agent.diffuse(x0, k, eps)  # k = K: pure noise, independent of a_h
        else:
            x_k = agent.diffuse(x0, k, eps)
            full = k == K
            x_k[full] = eps[full]
        c = agent.normalize_cond(cond)
        z = None if self.deterministic else noise[1:]
        x0_hat = agent.denoise(x_k, k, c, gen, deterministic=self.deterministic, backend=self.backend, z=z)
        out = agent.clip_to_bounds(agent.unnormalize_x(x0_hat))
        if per_row:
            zero = k == 0
            out[zero] = a_h[zero]
        return BlendResult(self._shape_out(out, single), self.effective_gamma(k), info)


@BLENDERS.decorator("confidence")
class ConfidenceBlender(DiffusionBlender):
    """Diffusion blending whose share per step reads the agent's confidence and the human's distance from it.

    At every call the agent draws ``samples`` actions for the state (pure noise through all K reverse steps, in
    its normalised action space). With μ_d and σ_d their mean and spread in dimension d (the dimensions that
    were not constant in the demonstrations), the human action's standardised distance from them is

        z = sqrt(mean_d ((n(a_h)_d − μ_d) / (σ_d + ``spread_floor``))²)

    large only where the agent is confident (small σ) *and* the human is far from it. The ramp
    r = clip((z − ``z_low``) / (``z_high`` − ``z_low``), 0, 1) and the support gate s set the weight
    w = s (``floor`` + (1 − ``floor``) r), which scales the requested γ: the row is blended as
    :class:`DiffusionBlender` at γ w (k = round(γ w K)).

    The support gate reads whether the agent has been trained on states like this one: with d the
    :meth:`~dexshare.agents.DiffusionAgent.support_distance` of the condition over m = ``support_episodes``
    demonstrations (the distance of the m-th nearest training episode) and R = ``support_radius``,
    s = clip(2 − 2 d / R, 0, 1): 1 up to R / 2, 0 from R on. An agent that extrapolates (few demonstrations, or
    a state away from all of them) is often confidently wrong, and even its light share then spoils the
    human's action: off its support (s = 0) the human action is returned bit for bit. With ``support_radius``
    None the gate is off (s = 1).
    Below ``z_low`` the human action is one the agent might have taken itself: it is blended at the light share
    γ ``floor`` (with ``floor`` = 0, returned bit for bit, k = 0); at ``z_high`` and beyond the requested γ is
    used. γ = 0 returns a_h without calling the network (the state still joins the agent's history).

    ``info`` adds ``z`` (B,), ``weight`` (B,), ``spread`` (B,) (the RMS of σ_d), ``support_distance`` and
    ``support`` (B,) (d and s; absent with the gate off). The returned ``gamma`` is
    the effective share of the blend (a float for a single action, (B,) for a batch).

    Args:
        agent: a fitted :class:`~dexshare.agents.DiffusionAgent` (``action_horizon`` 1).
        samples: agent samples per call (>= 2).
        z_low, z_high: the ramp of the weight, 0 <= z_low < z_high.
        spread_floor: added to σ_d [normalised units, the demonstrations' range is 2], > 0.
        floor: the least weight, in [0, 1): the share (as a fraction of γ) used however close the human is
            (default 0.05: k = 3 of K = 50 at γ = 1; 0 passes a close human action through bit for bit).
        support_radius: R of the support gate [normalised state units, RMS; the demonstrations' range is 2],
            > 0, or None (gate off). The agent must keep a support set (``DiffusionConfig.support_size`` > 0).
        support_episodes: m of the support gate, an integer >= 1 (an agent trained on fewer episodes never
            takes part: d is infinite).
        deterministic, backend, share_table, consensus: as for :class:`DiffusionBlender` (``consensus`` applies
            to the blend, not to the ``samples`` that measure the confidence).

    """

    name = "confidence"

    def __init__(
        self,
        agent: Agent,
        *,
        samples: int = 8,
        z_low: float = 4.0,
        z_high: float = 10.0,
        spread_floor: float = 0.05,
        floor: float = 0.05,
        support_radius: float | None = SUPPORT_RADIUS,
        support_episodes: int = SUPPORT_EPISODES,
        deterministic: bool = False,
        backend: Backend = "numpy",
        share_table: np.ndarray | None = None,
        consensus: int = 1,
    ) -> None:
        if support_radius is not None and (
            isinstance(support_radius, bool)
            or not isinstance(support_radius, (int, float))
            or not (np.isfinite(support_radius) and support_radius > 0)
        ):
            raise InvalidFieldError("support_radius", support_radius, "a number > 0, or None (no support gate)")
        if isinstance(support_episodes, bool) or not isinstance(support_episodes, int) or support_episodes < 1:
            raise InvalidFieldError("support_episodes", support_episodes, "an integer >= 1")
        if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not 0.0 <= floor < 1.0:
            raise InvalidFieldError("floor", floor, "a weight in [0, 1)")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
            raise InvalidFieldError("samples", samples, "an integer >= 2")
        for name, v in (("z_low", z_low), ("z_high", z_high), ("spread_floor", spread_floor)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise InvalidFieldError(name, v, "a finite number")
        if not 0.0 <= z_low < z_high:
            raise InvalidFieldError("z_low/z_high", (z_low, z_high), "0 <= z_low < z_high")
        if spread_floor <= 0.0:
            raise InvalidFieldError("spread_floor", spread_floor, "a number > 0")
        super().__init__(
            agent, deterministic=deterministic, backend=backend, share_table=share_table, consensus=consensus
        )
        if support_radius is not None and getattr(self.agent, "support", None) is None:
            raise IncompatibleAgentError(
                "ConfidenceBlender's support gate needs an agent that keeps its support set "
                "(DiffusionConfig.support_size > 0, fitted or loaded from a checkpoint saved with one); "
                "valid otherwise: support_radius=None (gate off)"
            )
        self.samples, self.z_low, self.z_high, self.spread_floor = samples, float(z_low), float(z_high), spread_floor
        self.floor = float(floor)
        self.support_radius = None if support_radius is None else float(support_radius)
        self.support_episodes = support_episodes

    def weight(self, a_h: np.ndarray, cond: np.ndarray, gen: np.random.Generator) -> dict[str, np.ndarray]:
        """``z``, ``weight`` and ``spread`` (each (B,)) of validated (B, D) ``a_h`` in the (B, C) condition."""
        agent = self.agent
        assert agent.action_norm is not None
        B, n, X = a_h.shape[0], self.samples, agent.x_dim
        norm_cond = agent.normalize_cond(cond)
        c = np.repeat(norm_cond, n, axis=0)
        x = agent.denoise(gen.standard_normal((B * n, X)), self.steps, c, gen, backend=self.backend)
        x = x.reshape(B, n, X)
        keep = ~agent.action_norm.constant
        if not np.any(keep):
            zeros = np.zeros(B)
            return {"z": zeros, "weight": np.full(B, self.floor), "spread": zeros.copy()}
        mu, sigma = x.mean(axis=1)[:, keep], x.std(axis=1, ddof=1)[:, keep]
        d = (agent.normalize_x(a_h)[:, keep] - mu) / (sigma + self.spread_floor)
        z = np.sqrt(np.mean(d**2, axis=1))
        ramp = np.clip((z - self.z_low) / (self.z_high - self.z_low), 0.0, 1.0)
        w = self.floor + (1.0 - self.floor) * ramp
        facts = {"z": z, "spread": np.sqrt(np.mean(sigma**2, axis=1))}
        if self.support_radius is not None:
            dist = agent.support_distance(norm_cond, self.support_episodes)
            gate = np.clip(2.0 - 2.0 * dist / self.support_radius, 0.0, 1.0)
            w = w * gate
            facts |= {"support_distance": dist, "support": gate}
        return facts | {"weight": w}

    def _blend(self, a_h: np.ndarray, state: Any, gamma: Any, rng: RngLike, single: bool) -> BlendResult:
        cond = self._condition(state, a_h.shape[0])
        if np.all(np.asarray(gamma) == 0.0):
            res = self._blend_cond(a_h, cond, gamma, as_generator(rng, self.agent._rng), single)
            return BlendResult(res.action, res.gamma, res.info | {"weight": np.zeros(a_h.shape[0])})
        gen = as_generator(rng, self.agent._rng)
        facts = self.weight(a_h, cond, gen)
        g = np.asarray(gamma, dtype=np.float64) * facts["weight"]
        res = self._blend_cond(a_h, cond, g, gen, single)
        eff = res.gamma
        if single:
            eff = float(np.asarray(eff).reshape(-1)[0])
        return BlendResult(res.action, eff, res.info | facts)


def make_blender(name: str, agent: Agent | None = None, **kwargs: Any) -> Blender:
    """A blender by registered name: ``identity``, or ``linear``, ``diffusion``, ``confidence`` (with an agent)."""
    cls = BLENDERS.get(name)
    if cls is IdentityBlender:
        return IdentityBlender(agent.action_dim if agent is not None else None)
    if agent is None:
        raise IncompatibleAgentError(f"blender {name!r} needs an agent; valid without one: identity")
    return cls(agent, **kwargs)  # type: ignore[call-arg]
