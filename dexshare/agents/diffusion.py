"""The diffusion assistive agent: a DDPM noise-prediction policy p(a | s) (the method's assistant).

Defaults follow the method's supplement: K = 50 diffusion steps, a sigmoid beta schedule from 1e-4 to 0.1,
a 4-layer softplus MLP with a step embedding, EMA weights. Two defaults depart from it: width 256 (the
supplement's 128 underfits the 22-dimensional hand actions) and learning rate 3e-3 (at 1e-3 the default 10,000
steps leave the denoiser underfitted); ``dexshare bench autonomy`` measures both, see ``docs/agents.md``. Optional
observation history (``obs_horizon``) and action chunking (``action_horizon``) as in Diffusion Policy;
both default to 1 (single step, as in the method). With a history, :meth:`DiffusionAgent.act` and the
blenders keep the last ``obs_horizon`` states of the episode themselves (:meth:`DiffusionAgent.observe`;
call ``reset()`` at every episode start), so a caller gives the current state only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dexshare.agents._arrays import RngLike, as_generator, check_finite, future_windows, history_windows
from dexshare.agents.base import AGENTS, Agent, TrainConfig
from dexshare.agents.schedule import SCHEDULES, NoiseSchedule, make_betas
from dexshare.errors import InvalidFieldError, NotFittedError, ShapeMismatchError, StateDimensionError

if TYPE_CHECKING:
    import torch

    from dexshare.agents.fast import FastDenoiser

Backend = Literal["numpy", "torch"]


@dataclass(frozen=True)
class DiffusionConfig(TrainConfig):
    """Settings of :class:`DiffusionAgent` (and the :class:`TrainConfig` fields).

    Attributes:
        diffusion_steps: K, the number of diffusion steps.
        beta_schedule: ``sigmoid`` (the method's), ``linear`` or ``cosine``.
        beta_start: beta of step 1.
        beta_end: beta of step K.
        emb_dim: width of the sinusoidal step embedding and of its two-layer MLP.
        clip_sample: clip the predicted x0 at every reverse step: to the normalised action box where the agent
            was given one (``fit(..., action_bounds=...)``), else to [-1, 1] (the demonstrations' range).
        obs_horizon: number of past states the policy sees (1 = the current state only).
        action_horizon: number of future actions predicted per sample (1 = no chunking).
        fast_dtype: precision of the numpy inference path (``float32`` or ``float64``).
        cond_noise: standard deviation of Gaussian noise added to the *normalised* condition (the state
            history) of every training sample, a fresh draw per step; 0 = none. The policy then learns the
            demonstrated action for every state near a demonstrated one, not only on the demonstrated path.
        support_size: how many normalised training conditions the agent keeps as its *support* (evenly spaced
            over the training set of its last fit or finetune; saved in the checkpoint), which
            :meth:`DiffusionAgent.support_distance` measures a state against; 0 = none kept.
        hidden: as in :class:`TrainConfig`, with the diffusion agent's own default 256.
        lr: as in :class:`TrainConfig`, with the diffusion agent's own default 3e-3.

    """

    hidden: int = 256
    lr: float = 3e-3
    diffusion_steps: int = 50
    beta_schedule: str = "sigmoid"
    beta_start: float = 1e-4
    beta_end: float = 0.1
    emb_dim: int = 32
    clip_sample: bool = True
    obs_horizon: int = 1
    action_horizon: int = 1
    fast_dtype: str = "float32"
    cond_noise: float = 0.0
    support_size: int = 4096

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.layers < 2:
            raise InvalidFieldError("layers", self.layers, "an integer >= 2 (linear layers of the MLP)")
        if not isinstance(self.diffusion_steps, int) or not 1 <= self.diffusion_steps <= 1000:
            raise InvalidFieldError("diffusion_steps", self.diffusion_steps, "an integer in [1, 1000]")
        if self.beta_schedule not in SCHEDULES:
            raise InvalidFieldError("beta_schedule", self.beta_schedule, "one of " + ", ".join(SCHEDULES))
        if not (0 < self.beta_start <= self.beta_end < 1):
            raise InvalidFieldError(
                "beta_start/beta_end", (self.beta_start, self.beta_end), "0 < beta_start <= beta_end < 1"
            )
        if not isinstance(self.emb_dim, int) or self.emb_dim < 2 or self.emb_dim % 2:
            raise InvalidFieldError("emb_dim", self.emb_dim, "an even integer >= 2")
        for name in ("obs_horizon", "action_horizon"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InvalidFieldError(name, v, "an integer >= 1")
        if self.fast_dtype not in ("float32", "float64"):
            raise InvalidFieldError("fast_dtype", self.fast_dtype, "one of 'float32', 'float64'")
        if not isinstance(self.support_size, int) or isinstance(self.support_size, bool) or self.support_size < 0:
            raise InvalidFieldError("support_size", self.support_size, "an integer >= 0 (0: keep no support)")
        if not isinstance(self.cond_noise, (int, float)) or isinstance(self.cond_noise, bool):
            raise InvalidFieldError("cond_noise", self.cond_noise, "a number in [0, 1] (normalised units)")
        if not 0.0 <= float(self.cond_noise) <= 1.0:
            raise InvalidFieldError("cond_noise", self.cond_noise, "a number in [0, 1] (normalised units)")


@AGENTS.decorator("diffusion")
class DiffusionAgent(Agent):
    """DDPM noise-prediction policy eps_theta(a_k, k, s) over normalised actions.

    ``x`` below is the normalised action (chunk) flattened to (B, X), X = action_horizon * D; ``cond`` the
    normalised state (history) flattened to (B, C), C = obs_horizon * S. State inputs are (S,) / (B, S) with
    ``obs_horizon == 1`` and (T, S) / (B, T, S) (oldest first) otherwise; actions come back as (D,) / (B, D),
    or (H, D) / (B, H, D) with chunking.
    """

    kind = "diffusion"
    config_cls = DiffusionConfig
    config: DiffusionConfig

    def __init__(self, config: DiffusionConfig | None = None) -> None:
        super().__init__(config)
        c = self.config
        self.schedule = NoiseSchedule(make_betas(c.beta_schedule, c.diffusion_steps, c.beta_start, c.beta_end))
        self._fast: FastDenoiser | None = None
        self._fast_version = -1
        self._ab_t: torch.Tensor | None = None
        self._history: np.ndarray | None = None  # (T, S) unnormalised, see observe()
        self.support: np.ndarray | None = None  # (M, C) normalised training conditions, see support_distance()
        self.support_episode: np.ndarray | None = None  # (M,) the training episode of each support row
        self._support_cache: tuple[np.ndarray, ...] | None = None  # see _support_tables()
        self.stateful = self.config.obs_horizon > 1

    # ------------------------------------------------------------------------------------------ dimensions
    @property
    def steps(self) -> int:
        """K, the number of diffusion steps."""
        return self.schedule.steps

    @property
    def x_dim(self) -> int:
        """X = action_horizon * D, the size of one flattened sample."""
        assert self.action_dim is not None
        return self.config.action_horizon * self.action_dim

    @property
    def cond_dim(self) -> int:
        """C = obs_horizon * S, the size of the flattened condition."""
        assert self.state_dim is not None
        return self.config.obs_horizon * self.state_dim

    # ------------------------------------------------------------------------------------------ training
    def _build_net(self) -> torch.nn.Module:
        from dexshare.agents._nets import DenoiserMLP

        c = self.config
        return DenoiserMLP(self.x_dim, self.cond_dim, c.hidden, c.layers, c.emb_dim)

    def _dataset(self, s: np.ndarray, a: np.ndarray, ends: np.ndarray) -> dict[str, np.ndarray]:
        c = self.config
        cond = history_windows(s, ends, c.obs_horizon).reshape(s.shape[0], -1)
        x0 = future_windows(a, ends, c.action_horizon).reshape(a.shape[0], -1)
        return {"cond": cond, "x0": x0}

    def _extras(self, gen: torch.Generator, batch: int) -> dict[str, torch.Tensor]:
        import torch

        k = torch.randint(1, self.steps + 1, (batch,), generator=gen)
        noise = torch.randn(batch, self.x_dim, generator=gen)
        out = {"k": k, "noise": noise}
        if self.config.cond_noise > 0:  # drawn only when asked: the default keeps the stream of draws unchanged
            out["cond_noise"] = self.config.cond_noise * torch.randn(batch, self.cond_dim, generator=gen)
        return out

    def _loss(self, net: Any, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        import torch

        if self._ab_t is None:
            self._ab_t = torch.tensor(self.schedule.alpha_bar, dtype=torch.float32)
        ab = self._ab_t[batch["k"]][:, None]
        x_k = ab.sqrt() * batch["x0"] + (1.0 - ab).sqrt() * batch["noise"]
        cond = batch["cond"] + batch["cond_noise"] if "cond_noise" in batch else batch["cond"]
        pred = net(x_k, batch["k"], cond)
        return torch.nn.functional.mse_loss(pred, batch["noise"])

    def _train(
        self, s: np.ndarray, a: np.ndarray, ends: np.ndarray, steps: int, seed: int, info: dict[str, Any]
    ) -> Any:
        result = super()._train(s, a, ends, steps, seed, info)
        M = self.config.support_size
        if M == 0:
            self.support = self.support_episode = None
            return result
        assert self.state_norm is not None
        cond = history_windows(self.state_norm.normalize(s), ends, self.config.obs_horizon).reshape(s.shape[0], -1)
        rows = np.unique(np.linspace(0, cond.shape[0] - 1, min(M, cond.shape[0])).round().astype(int))
        self.support = np.ascontiguousarray(cond[rows], dtype=np.float32)
        self.support_episode = np.searchsorted(ends, rows, side="right").astype(np.int64)
        return result

    def support_distance(self, cond: np.ndarray, episodes: int = 1) -> np.ndarray:
        """(B,) RMS distance of each *normalised* (B, C) condition to the agent's support, over ``episodes``.

        The support is the normalised training conditions the agent keeps (``config.support_size``), each with
        the training episode it came from. With ``episodes`` m, the distance is that of the m-th nearest
        *episode* (an episode's distance: its nearest kept row; the root mean square over the C dimensions):
        small only where at least m demonstrations passed near this state, infinite where the agent was trained
        on fewer than m episodes. Raises :class:`~dexshare.errors.NotFittedError` for an agent that keeps no
        support (``support_size`` 0), :class:`~dexshare.errors.InvalidFieldError` for m < 1.
        """
        self._require_fitted("support_distance")
        if self.support is None or self.support_episode is None:
            raise NotFittedError(
                "the agent keeps no support set (DiffusionConfig.support_size = 0): fit it with support_size > 0"
            )
        if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
            raise InvalidFieldError("episodes", episodes, "an integer >= 1")
        q = np.asarray(cond, dtype=np.float64).reshape(-1, self.cond_dim)
        sup, sup_sq, starts = self._support_tables()
        d2 = np.maximum((q**2).sum(1)[:, None] + sup_sq[None, :] - 2.0 * q @ sup.T, 0.0) / self.cond_dim
        if starts.size < episodes:
            return np.full(q.shape[0], np.inf)
        per_episode = np.minimum.reduceat(d2, starts, axis=1)  # (B, E)
        return np.sqrt(np.partition(per_episode, episodes - 1, axis=1)[:, episodes - 1])

    def _support_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The support in float64 (M, C), its rows' squared norms (M,) and each episode's first row (E,).

        Computed once per support set (it is read at every blended step), again whenever ``support`` or
        ``support_episode`` is replaced.
        """
        sup, episode, cache = self.support, self.support_episode, self._support_cache
        assert sup is not None and episode is not None
        if cache is None or cache[0] is not sup or cache[1] is not episode:
            sup64 = sup.astype(np.float64)
            starts = np.flatnonzero(np.r_[True, np.diff(episode) != 0])  # rows are in episode order
            cache = self._support_cache = (sup, episode, sup64, (sup64**2).sum(1), starts)
        return cache[2], cache[3], cache[4]

    def _tensors(self) -> dict[str, Any]:
        import torch

        out = super()._tensors()
        if self.support is not None and self.support_episode is not None:
            out["extra.support"] = torch.from_numpy(self.support)
            out["extra.support_episode"] = torch.from_numpy(self.support_episode)
        return out

    def _restore(self, tensors: dict[str, Any], path: Any) -> None:
        from dexshare.errors import CheckpointMismatchError

        t, e = tensors.get("extra.support"), tensors.get("extra.support_episode")
        if t is None and e is None:
            self.support = self.support_episode = None
            return
        if t is None or e is None or t.ndim != 2 or t.shape[1] != self.cond_dim or t.shape[0] < 1:
            raise CheckpointMismatchError(
                f"extra.support {None if t is None else tuple(t.shape)} and extra.support_episode "
                f"{None if e is None else tuple(e.shape)}; expected (M >= 1, {self.cond_dim}) and (M,)",
                path=str(path),
            )
        if tuple(e.shape) != (t.shape[0],) or bool((e.diff() < 0).any()):
            raise CheckpointMismatchError(
                f"extra.support_episode {tuple(e.shape)}: expected (M,) = ({t.shape[0]},), non-decreasing",
                path=str(path),
            )
        self.support = np.ascontiguousarray(t.numpy(), dtype=np.float32)
        self.support_episode = np.ascontiguousarray(e.numpy(), dtype=np.int64)

    # ------------------------------------------------------------------------------------------ inputs
    def check_state(self, state: Any) -> tuple[np.ndarray, bool]:
        """A state (history) as a finite (B, C) float64 array of *unnormalised* values, and whether single."""
        self._require_fitted("check_state")
        assert self.state_dim is not None
        T, S = self.config.obs_horizon, self.state_dim
        try:
            arr = np.asarray(state, dtype=np.float64)
        except (TypeError, ValueError):
            raise ShapeMismatchError("state", (), [f"({S},)", f"(B, {S})"]) from None
        valid = [f"({S},)", f"(B, {S})"] if T == 1 else [f"({T}, {S})", f"(B, {T}, {S})"]
        base_ndim = 1 if T == 1 else 2
        if arr.ndim not in (base_ndim, base_ndim + 1) or arr.size == 0:
            raise ShapeMismatchError("state", arr.shape, valid)
        if arr.shape[-1] != S:
            raise StateDimensionError("state", arr.shape, valid)
        if T > 1 and arr.shape[-2] != T:
            raise ShapeMismatchError("state", arr.shape, valid)
        check_finite("state", arr)
        single = arr.ndim == base_ndim
        return arr.reshape(1 if single else arr.shape[0], T * S), single

    def observe(self, state: Any) -> Any:
        """The agent's input for ``state``, keeping the episode's state history where it has one.

        With ``obs_horizon`` T > 1, a single current state (S,) is appended to the history of the states given
        since :meth:`reset` and the (T, S) window ending at it is returned (oldest first; at the first call
        after a reset, the state repeated T times, as training pads the start of an episode). Anything else
        (T = 1, or an explicit (T, S) / (B, T, S) history) is returned unchanged, for :meth:`check_state` to
        validate. A state that is rejected leaves the history as it was.
        """
        T = self.config.obs_horizon
        if T == 1:
            return state
        arr = np.asarray(state, dtype=np.float64)
        if arr.ndim != 1:
            return state
        self._require_fitted("observe")
        S = self.state_dim
        if arr.shape != (S,):
            raise StateDimensionError("state", arr.shape, [f"({S},) the current state", f"({T}, {S})"])
        check_finite("state", arr)
        if self._history is None:
            self._history = np.repeat(arr[None, :], T, axis=0)
        else:
            self._history = np.concatenate([self._history[1:], arr[None, :]], axis=0)
        return self._history.copy()

    @property
    def history(self) -> np.ndarray | None:
        """A copy of the (T, S) state history kept by :meth:`observe` (oldest first); ``None`` before any state."""
        return None if self._history is None else self._history.copy()

    def reset(self) -> None:
        """Forget the state history kept by :meth:`observe` (call at the start of every episode)."""
        self._history = None

    def act(self, state: Any, rng: RngLike = None, *, deterministic: bool = False) -> np.ndarray:
        """The action for the current state (S,) or for an explicit history (T, S) / (B, T, S).

        The current state's history is kept by :meth:`observe`; see :meth:`Agent.act` for the arguments.
        """
        return super().act(self.observe(state), rng, deterministic=deterministic)

    def normalize_cond(self, cond: np.ndarray) -> np.ndarray:
        """Unnormalised flattened condition (B, C) -> normalised (B, C)."""
        assert self.state_norm is not None
        B = cond.shape[0]
        return self.state_norm.normalize(cond.reshape(B, self.config.obs_horizon, -1)).reshape(B, -1)

    # ------------------------------------------------------------------------------------------ sampling
    def clip_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low (X,), high (X,)) the normalised box the sampler clips x0 to (``clip_sample``).

        The action box given to :meth:`fit`, normalised with the action normaliser (per dimension, so it need
        not be symmetric), repeated over the action horizon; [-1, 1] (the demonstrations' range) without a box.
        """
        self._require_fitted("clip_box")
        assert self.action_norm is not None
        H = self.config.action_horizon
        if self.action_bounds is None:
            return -np.ones(self.x_dim), np.ones(self.x_dim)
        low, high = (np.tile(self.action_norm.normalize(b), H) for b in self.action_bounds)
        return low, high

    def fast_denoiser(self) -> FastDenoiser:
        """The numpy reverse process of the current inference weights (rebuilt after the weights change)."""
        from dexshare.agents.fast import FastDenoiser

        if self._fast is None or self._fast_version != self.version:
            low, high = self.clip_box()
            self._fast = FastDenoiser(
                self.inference_net,
                self.schedule,
                clip_sample=self.config.clip_sample,
                dtype=self.config.fast_dtype,
                clip_low=low,
                clip_high=high,
            )
            self._fast_version = self.version
        return self._fast

    def diffuse(self, x0: np.ndarray, k: int | np.ndarray, noise: np.ndarray) -> np.ndarray:
        """Closed-form forward diffusion of normalised x0 (B, X) to step k with the agent's schedule."""
        return self.schedule.diffuse(x0, k, noise)

    def denoise(
        self,
        x_k: np.ndarray,
        k: int | np.ndarray,
        cond: np.ndarray,
        rng: RngLike = None,
        *,
        deterministic: bool = False,
        backend: Backend = "numpy",
        z: np.ndarray | None = None,
    ) -> np.ndarray:
        """Run the k reverse steps k -> 0 from the normalised sample ``x_k`` (B, X).

        Args:
            x_k: (B, X) normalised sample at step k.
            k: start step in 0 .. K, an int or a (B,) integer array (one start step per row).
            cond: (B, C) *normalised* condition (see :meth:`normalize_cond`).
            rng: numpy Generator or seed for the DDPM noise; ``None`` the agent's own stream.
            deterministic: DDIM (eta = 0) reverse steps: no noise is drawn.
            backend: ``numpy`` (the fast path) or ``torch`` (the network itself; the reference).
            z: (k_max, B, X) the standard-normal draws of the DDPM steps (``z[j - 1]`` for step j -> j - 1)
                instead of drawing them from ``rng``.

        Returns:
            (B, X) normalised x_0 (float64).

        """
        self._require_fitted("denoise")
        gen = as_generator(rng, self._rng)
        k_max = int(np.max(k))
        B = x_k.shape[0]
        if deterministic or k_max == 0:
            z = None
        elif z is None:
            z = gen.standard_normal((k_max, B, self.x_dim))
        elif z.shape != (k_max, B, self.x_dim):
            raise ShapeMismatchError("z", z.shape, [f"({k_max}, {B}, {self.x_dim})"])
        if backend == "numpy":
            return self.fast_denoiser().run(x_k, k, cond, z, deterministic=deterministic)
        if backend == "torch":
            return self._denoise_torch(x_k, k, cond, z, deterministic)
        from dexshare.errors import UnknownChoiceError

        raise UnknownChoiceError("backend", backend, ("numpy", "torch"))

    def _denoise_torch(
        self, x_k: np.ndarray, k: int | np.ndarray, cond: np.ndarray, z: np.ndarray | None, deterministic: bool
    ) -> np.ndarray:
        import torch

        net = self.inference_net
        c0, ck, sigma = (torch.tensor(t, dtype=torch.float32) for t in self.schedule.coefficients(deterministic))
        a = torch.tensor(self.schedule.a, dtype=torch.float32)
        b = torch.tensor(self.schedule.b, dtype=torch.float32)
        k_arr = torch.as_tensor(np.broadcast_to(np.asarray(k), (x_k.shape[0],)).copy())
        x = torch.as_tensor(x_k, dtype=torch.float32)
        c = torch.as_tensor(cond, dtype=torch.float32)
        zt = None if z is None else torch.as_tensor(z, dtype=torch.float32)
        lo, hi = (torch.as_tensor(v, dtype=torch.float32) for v in self.clip_box())
        with torch.no_grad():
            for j in range(int(k_arr.max()), 0, -1):
                eps = net(x, torch.full((x.shape[0],), j, dtype=torch.long), c)
                x0 = a[j] * x - b[j] * eps
                if self.config.clip_sample:
                    x0 = torch.clamp(x0, lo, hi)
                x_new = c0[j] * x0 + ck[j] * x
                if zt is not None:
                    x_new = x_new + sigma[j] * zt[j - 1]
                x = torch.where((k_arr >= j)[:, None], x_new, x)
        return x.double().numpy()

    def sample(
        self,
        state: Any,
        n: int = 1,
        rng: RngLike = None,
        *,
        deterministic: bool = False,
        backend: Backend = "numpy",
    ) -> np.ndarray:
        """``n`` action samples per state, from pure noise through all K reverse steps.

        Returns (n, D) for a single state and (B, n, D) for a batch (with chunking, (..., H, D)).
        """
        cond, single = self.check_state(state)
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ShapeMismatchError("n", (), ["an integer >= 1"])
        gen = as_generator(rng, self._rng)
        B = cond.shape[0]
        c = np.repeat(self.normalize_cond(cond), n, axis=0)
        x_K = gen.standard_normal((B * n, self.x_dim))
        x0 = self.denoise(x_K, self.steps, c, gen, deterministic=deterministic, backend=backend)
        out = self.clip_to_bounds(self.unnormalize_x(x0)).reshape(B, n, *self._action_shape())
        return out[0] if single else out

    def _action_shape(self) -> tuple[int, ...]:
        assert self.action_dim is not None
        H = self.config.action_horizon
        return (self.action_dim,) if H == 1 else (H, self.action_dim)

    def normalize_x(self, actions: np.ndarray) -> np.ndarray:
        """Unnormalised actions (B, D) or chunks (B, H, D) -> normalised flattened (B, X)."""
        assert self.action_norm is not None
        a = np.asarray(actions, dtype=np.float64)
        return self.action_norm.normalize(a).reshape(a.shape[0], -1)

    def unnormalize_x(self, x: np.ndarray) -> np.ndarray:
        """Normalised flattened (B, X) -> unnormalised (B, D) or (B, H, D)."""
        assert self.action_norm is not None
        B = x.shape[0]
        return self.action_norm.unnormalize(x.reshape(B, self.config.action_horizon, -1)).reshape(
            B, *self._action_shape()
        )

    def _act(self, state: np.ndarray, rng: np.random.Generator, deterministic: bool) -> np.ndarray:
        c = self.normalize_cond(state)
        x_K = rng.standard_normal((state.shape[0], self.x_dim))
        return self.unnormalize_x(self.denoise(x_K, self.steps, c, rng, deterministic=deterministic))
