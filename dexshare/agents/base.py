"""The :class:`Agent` ABC: fit / finetune / act / save / load, with the training loop (single process or DDP).

Every agent maps a state (S,) or (B, S) to an action (D,) or (B, D); states and actions are normalised to
[-1, 1] with :class:`~dexshare.agents.normalizer.MinMaxNormalizer` fitted on the data of the first ``fit``
and kept (saved with the weights) afterwards, because the weights depend on it.

An agent may be given its task's action box (``fit(..., action_bounds=(low, high))``), kept and saved like the
normalisers: every action it returns lies within it (the diffusion sampler clips x0 to it, not to the data range).

Training draws the *global* batch (indices and any noise) from one seeded torch generator, identically on
every process. Launched with ``torchrun`` (``WORLD_SIZE > 1``), :meth:`Agent.fit` joins the process group
(gloo on CPU, nccl on CUDA) and each rank takes its contiguous slice of the global batch; DDP averages the
gradients, so a step equals the single-process step on the same global batch. Every rank holds the whole
dataset (the demonstrations are small); only the batch is split.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from dexshare.agents._arrays import (
    RngLike,
    active_frames,
    as_generator,
    as_states,
    training_arrays,
)
from dexshare.agents._bounds import box_tensors, check_action_bounds, clip_to_box, out_of_bounds_fraction, read_box
from dexshare.agents._checkpoint import (
    CONFIG_FILE,
    WEIGHTS_FILE,
    check_checkpoint_target,
    check_finite_tensors,
    check_weights_hash,
    read_checkpoint_files,
    write_checkpoint_folder,
)
from dexshare.agents._distributed import distributed_context
from dexshare.agents.config import TrainConfig
from dexshare.agents.normalizer import MinMaxNormalizer
from dexshare.config import from_mapping, to_dict
from dexshare.errors import (
    CheckpointError,
    CheckpointMismatchError,
    ConfigError,
    DistributedTrainingError,
    InvalidFieldError,
    NotFittedError,
    ShapeMismatchError,
    StateDimensionError,
    UnknownAgentError,
)
from dexshare.registry import Registry

if TYPE_CHECKING:
    import torch

FORMAT = "dexshare.agent"
FORMAT_VERSION = 2

__all__ = ["AGENTS", "FORMAT", "FORMAT_VERSION", "Agent", "TrainConfig", "TrainResult", "load_agent"]


@dataclass(frozen=True)
class TrainResult:
    """What one :meth:`Agent.fit` / :meth:`Agent.finetune` call did.

    Attributes:
        steps: optimisation steps run.
        samples: training samples (state-action pairs) given.
        episodes: episodes given.
        wall_s: wall time of the optimisation [s].
        loss_first: mean loss over the first 5 % of the steps.
        loss_last: mean loss over the last 5 % of the steps.
        world_size: number of data-parallel processes.
        info: extra facts, e.g. ``states_out_of_range`` (fraction of finetune samples outside the normaliser's
            fitted range, which is kept from the first fit).

    """

    steps: int
    samples: int
    episodes: int
    wall_s: float
    loss_first: float
    loss_last: float
    world_size: int
    info: dict[str, Any] = field(default_factory=dict)


AGENTS: Registry[type[Agent]] = Registry("agent", UnknownAgentError)


class Agent(ABC):
    """A policy p(a | s) trained on demonstrations; the plug point for assistive agents and baselines.

    Subclasses give the network (:meth:`_build_net`), the training targets (:meth:`_dataset`), the loss
    (:meth:`_loss`) and the action (:meth:`_act`); this base class holds the normalisers, the training loop
    (single process or DDP), the EMA weights, input checks and the checkpoint format.
    """

    kind: ClassVar[str] = ""
    config_cls: ClassVar[type[TrainConfig]] = TrainConfig
    #: keeps a per-episode memory that must see every state (see :meth:`reset`); set per instance where it
    #: depends on the config (a DiffusionAgent with a state history)
    stateful: bool = False

    def __init__(self, config: TrainConfig | None = None) -> None:
        cfg = config if config is not None else self.config_cls()
        if not isinstance(cfg, self.config_cls):
            raise InvalidFieldError("config", type(cfg).__name__, f"a {self.config_cls.__name__}")
        self.config = cfg
        self.state_dim: int | None = None
        self.action_dim: int | None = None
        self.state_norm: MinMaxNormalizer | None = None
        self.action_norm: MinMaxNormalizer | None = None
        self.action_bounds: tuple[np.ndarray, np.ndarray] | None = None  # (low, high) (D,) given to fit, or None
        self.rounds = 0
        self.steps_trained = 0
        self.version = 0  # bumped whenever the weights change (caches such as the numpy path key on it)
        self._net: Any = None
        self._ema: Any = None
        self._rng = np.random.default_rng(cfg.seed)

    # ------------------------------------------------------------------------------------------ subclass API
    @abstractmethod
    def _build_net(self) -> torch.nn.Module:
        """A freshly initialised network for ``state_dim`` / ``action_dim``."""

    @abstractmethod
    def _dataset(self, s: np.ndarray, a: np.ndarray, ends: np.ndarray) -> dict[str, np.ndarray]:
        """Training arrays (first axis = sample) from normalised states, actions and episode ends."""

    @abstractmethod
    def _loss(self, net: Any, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """The mean loss of a (local) batch; ``net`` may be DDP-wrapped."""

    @abstractmethod
    def _act(self, state: np.ndarray, rng: np.random.Generator, deterministic: bool) -> np.ndarray:
        """Normalised actions for validated states (B, S) -> (B, D) in the original units."""

    def _extras(self, gen: torch.Generator, batch: int) -> dict[str, torch.Tensor]:
        """Random draws of a global batch besides the indices (e.g. diffusion noise); none by default."""
        return {}

    def _restore(self, tensors: dict[str, Any], path: Path) -> None:  # noqa: B027  (a hook, a no-op by default)
        """Read a subclass's own ``extra.*`` checkpoint tensors (those its ``_tensors`` adds); none by default."""

    # ------------------------------------------------------------------------------------------ properties
    @property
    def fitted(self) -> bool:
        """Whether the agent has weights (after fit or load)."""
        return self._net is not None

    def _require_fitted(self, what: str) -> None:
        if not self.fitted:
            raise NotFittedError(f"{type(self).__name__}.{what}() needs a fitted agent: call fit(...) or load(dir)")

    @property
    def inference_net(self) -> Any:
        """The network used to act: the EMA weights where EMA is on."""
        self._require_fitted("inference_net")
        return self._ema if self._ema is not None else self._net

    def check_state(self, state: Any) -> tuple[np.ndarray, bool]:
        """A state (S,) or (B, S) as a finite (B, S) float64 array and whether it was a single state.

        Raises :class:`~dexshare.errors.StateDimensionError` / ``ShapeMismatchError`` / ``NonFiniteError``.
        """
        self._require_fitted("check_state")
        assert self.state_dim is not None
        return as_states(state, self.state_dim), np.ndim(state) == 1

    # ------------------------------------------------------------------------------------------ training
    def fit(
        self,
        states: Any,
        actions: Any,
        episode_ends: Any = None,
        *,
        steps: int | None = None,
        seed: int | None = None,
        action_bounds: tuple[Any, Any] | None = None,
    ) -> TrainResult:
        """Fit from scratch: normalisers from the data, fresh weights, ``config.steps`` optimisation steps.

        Args:
            states: (N, S) states.
            actions: (N, D) actions, ``actions[t]`` taken in ``states[t]``.
            episode_ends: (E,) exclusive end index of each episode (the last is N); ``None`` = one episode.
                History and chunk windows never cross an episode boundary.
            steps: overrides ``config.steps``.
            seed: overrides ``config.seed`` for the initialisation and the batches.
            action_bounds: (low (D,), high (D,)) the task's action box, or None; checked first (``ShapeMismatchError``,
                ``InvalidFieldError``). ``TrainResult.info["actions_out_of_bounds"]``: training actions outside it.

        """
        import torch

        s, a, ends = training_arrays(states, actions, episode_ends, smooth=self.config.action_smoothing)
        bounds = None if action_bounds is None else check_action_bounds(action_bounds, a.shape[1])
        self.state_dim, self.action_dim = s.shape[1], a.shape[1]
        self.state_norm = MinMaxNormalizer.fit(s, min_half_range=self.config.state_min_range)
        self.action_norm = MinMaxNormalizer.fit(a)
        self.action_bounds = bounds
        info = {} if bounds is None else {"actions_out_of_bounds": out_of_bounds_fraction(a, bounds)}
        seed = self.config.seed if seed is None else seed
        torch.manual_seed(seed)
        self._net = self._build_net()
        self._ema = self._copy_net(self._net) if self.config.ema_decay > 0 else None
        self.rounds = 0
        self.steps_trained = 0
        return self._train(s, a, ends, self.config.steps if steps is None else steps, seed, info)

    def finetune(
        self, states: Any, actions: Any, episode_ends: Any = None, *, steps: int | None = None, seed: int | None = None
    ) -> TrainResult:
        """Continue training the current weights (and EMA) on the given data for ``config.finetune_steps``.

        The normalisers are kept from the first fit (the weights depend on them); the fraction of samples
        outside their fitted range is reported in ``TrainResult.info``. Pass the whole aggregated dataset
        (not only the new round) to avoid forgetting. A new optimiser is created for each call.
        """
        self._require_fitted("finetune")
        s, a, ends = training_arrays(states, actions, episode_ends, smooth=self.config.action_smoothing)
        assert self.state_dim is not None and self.action_dim is not None
        if s.shape[1] != self.state_dim:
            raise StateDimensionError("states", s.shape, [f"(N, {self.state_dim})"])
        if a.shape[1] != self.action_dim:
            raise ShapeMismatchError("actions", a.shape, [f"(N, {self.action_dim})"])
        assert self.state_norm is not None and self.action_norm is not None
        info = {
            "states_out_of_range": float(np.mean(np.any(np.abs(self.state_norm.normalize(s)) > 1 + 1e-9, axis=1))),
            "actions_out_of_range": float(np.mean(np.any(np.abs(self.action_norm.normalize(a)) > 1 + 1e-9, axis=1))),
        }
        if self.action_bounds is not None:
            info["actions_out_of_bounds"] = out_of_bounds_fraction(a, self.action_bounds)
        self.rounds += 1
        seed = self.config.seed + 7919 * self.rounds if seed is None else seed
        return self._train(s, a, ends, self.config.finetune_steps if steps is None else steps, seed, info)

    @staticmethod
    def _copy_net(net: Any) -> Any:
        import copy

        return copy.deepcopy(net).requires_grad_(False)  # the EMA copy is never trained by the optimiser

    def _train(
        self, s: np.ndarray, a: np.ndarray, ends: np.ndarray, steps: int, seed: int, info: dict[str, Any]
    ) -> TrainResult:
        import math

        import torch

        assert self.state_norm is not None and self.action_norm is not None
        cfg = self.config
        world, rank = distributed_context()
        if cfg.batch_size % world:
            raise DistributedTrainingError(
                f"batch_size {cfg.batch_size} is not divisible by the world size {world}; "
                f"valid batch sizes: multiples of {world}"
            )
        local = cfg.batch_size // world
        data_np = self._dataset(self.state_norm.normalize(s), self.action_norm.normalize(a), ends)
        if cfg.idle_window:
            if a.shape[1] < 6:
                raise InvalidFieldError(
                    "idle_window", cfg.idle_window, f"0 for {a.shape[1]}-D actions (a pause is read from [dp, dr, ...])"
                )
            keep = active_frames(
                a,
                ends,
                cfg.idle_window,
                move_m=cfg.idle_move_m,
                turn_rad=cfg.idle_turn_rad,
                fingers=cfg.idle_fingers,
                keep=cfg.idle_keep,
            )
            data_np = {k: v[keep] for k, v in data_np.items()}
            info = info | {"idle_frames_dropped": float(1.0 - keep.mean())}
        data = {k: torch.from_numpy(np.ascontiguousarray(v, dtype=np.float32)) for k, v in data_np.items()}
        n = next(iter(data.values())).shape[0]
        net = self._net
        train_net: Any = net
        if world > 1:
            from torch.nn.parallel import DistributedDataParallel

            train_net = DistributedDataParallel(net)
        net.train()
        opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=True)
        warm = cfg.warmup_steps

        def lr_factor(t: int) -> float:
            if t < warm:
                return (t + 1) / warm
            if cfg.lr_schedule == "constant" or steps <= warm:
                return 1.0
            return 0.1 + 0.9 * 0.5 * (1.0 + math.cos(math.pi * (t - warm) / (steps - warm)))

        sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_factor)
        gen = torch.Generator().manual_seed(seed)
        ema_params = list(self._ema.parameters()) if self._ema is not None else []
        params = list(net.parameters())
        losses = np.empty(steps)
        sl = slice(rank * local, (rank + 1) * local)
        threads = torch.get_num_threads()
        if cfg.num_threads:
            torch.set_num_threads(cfg.num_threads)
        try:
            wall = self._loop(train_net, net, opt, sched, gen, data, n, sl, steps, ema_params, params, losses)
        finally:
            torch.set_num_threads(threads)
        net.eval()
        self.steps_trained += steps
        self.version += 1
        m = max(1, steps // 20)
        return TrainResult(
            steps=steps,
            samples=int(s.shape[0]),
            episodes=int(ends.shape[0]),
            wall_s=wall,
            loss_first=float(losses[:m].mean()) if steps else float("nan"),
            loss_last=float(losses[-m:].mean()) if steps else float("nan"),
            world_size=world,
            info=info,
        )

    def _loop(
        self,
        train_net: Any,
        net: Any,
        opt: Any,
        sched: Any,
        gen: Any,
        data: dict[str, Any],
        n: int,
        sl: slice,
        steps: int,
        ema_params: list[Any],
        params: list[Any],
        losses: np.ndarray,
    ) -> float:
        import torch

        cfg = self.config
        t0 = time.perf_counter()
        for step in range(steps):
            idx = torch.randint(n, (cfg.batch_size,), generator=gen)[sl]
            extras = self._extras(gen, cfg.batch_size)
            batch = {k: v[idx] for k, v in data.items()} | {k: v[sl] for k, v in extras.items()}
            loss = self._loss(train_net, batch)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            losses[step] = float(loss.detach())
            if ema_params:
                t = self.steps_trained + step
                decay = min(cfg.ema_decay, (1.0 + t) / (10.0 + t))
                with torch.no_grad():
                    torch._foreach_lerp_(ema_params, params, 1.0 - decay)
        return time.perf_counter() - t0

    # ------------------------------------------------------------------------------------------ acting
    def act(self, state: Any, rng: RngLike = None, *, deterministic: bool = False) -> np.ndarray:
        """The agent's action for a state (S,) -> (D,) or a batch (B, S) -> (B, D), in the original units.

        Args:
            state: (S,) or (B, S).
            rng: a numpy Generator or an int seed for stochastic agents; ``None`` uses the agent's own stream.
            deterministic: for stochastic agents, a deterministic action (e.g. DDIM from seeded noise).

        """
        x, single = self.check_state(state)
        out = self.clip_to_bounds(self._act(x, as_generator(rng, self._rng), deterministic))
        return out[0] if single else out

    def clip_to_bounds(self, actions: np.ndarray) -> np.ndarray:
        """``actions`` (..., D) clipped to :attr:`action_bounds` (float64, exact); unchanged without a box."""
        return clip_to_box(actions, self.action_bounds)

    def reset(self) -> None:
        """Forget any per-episode memory (history-based agents); a no-op for memoryless agents."""
        return None

    # ------------------------------------------------------------------------------------------ checkpoints
    def _tensors(self) -> dict[str, Any]:
        import torch

        assert self.state_norm is not None and self.action_norm is not None
        out: dict[str, Any] = {f"net.{k}": v.detach().contiguous() for k, v in self._net.state_dict().items()}
        if self._ema is not None:
            out |= {f"ema.{k}": v.detach().contiguous() for k, v in self._ema.state_dict().items()}
        for prefix, norm in (("norm.state", self.state_norm), ("norm.action", self.action_norm)):
            out |= {k: torch.from_numpy(v) for k, v in norm.tensors(prefix).items()}
        out |= {k: torch.from_numpy(v) for k, v in box_tensors(self.action_bounds).items()}
        return out

    def weights_digest(self) -> str:
        """A SHA-256 of the fitted tensors (names, dtypes, shapes and values, in name order).

        The identity of this fitted agent, the same after :meth:`save` and :meth:`load`, e.g. for what was
        learned about it (a loop's outcome schedule). Not the checkpoint file's hash: that file's header order
        is not fixed.
        """
        self._require_fitted("digest")
        h = hashlib.sha256(self.kind.encode())
        for name, t in sorted(self._tensors().items()):
            arr = t.detach().cpu().contiguous().numpy()
            h.update(f"{name}|{arr.dtype.str}|{arr.shape}".encode())
            h.update(arr.tobytes())
        return h.hexdigest()

    def save(self, directory: str | Path) -> Path:
        """Write ``config.json`` (kind, config, dims, the weights' SHA-256) and ``model.safetensors`` atomically.

        No pickle: the checkpoint loads without executing code. The optimiser state is not saved
        (:meth:`finetune` starts a new optimiser each call).

        The checkpoint is built in a temporary folder beside ``directory`` (``.<name>.tmp-*``): the weights,
        then ``config.json`` recording their SHA-256, each fsynced; the folder is then put in place with one
        rename (an atomic exchange with the previous checkpoint where Linux offers ``renameat2``; elsewhere
        the previous folder is renamed aside first) and the previous checkpoint removed. A reader, or a process
        killed at any point, therefore sees the previous checkpoint, the new one, or (only on that fallback,
        between its two renames) none, never the config of one save with the weights of another. Temporary
        folders left by a killed save are removed by the next save of the same checkpoint (one saver per
        checkpoint at a time).

        Raises:
            NotFittedError: the agent was never fitted or loaded.
            CheckpointError, OutputNotWritableError: see :func:`~dexshare.agents._checkpoint.check_checkpoint_target`.

        """
        from safetensors.torch import save as save_bytes

        self._require_fitted("save")
        path = check_checkpoint_target(directory)
        data = save_bytes(self._tensors(), metadata={"format": FORMAT, "kind": self.kind})
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "kind": self.kind,
            "config": to_dict(self.config),
            "state_dim": self.state_dim,
            "action_dim": self.action_dim,
            "rounds": self.rounds,
            "steps_trained": self.steps_trained,
            "weights_sha256": hashlib.sha256(data).hexdigest(),
        }
        write_checkpoint_folder(path, {WEIGHTS_FILE: data, CONFIG_FILE: (json.dumps(meta, indent=2) + "\n").encode()})
        return path

    @classmethod
    def load(cls, directory: str | Path, *, expected_config: TrainConfig | None = None) -> Agent:
        """Load a checkpoint written by :meth:`save`; ``Agent.load`` dispatches on the stored kind.

        Both files are read from the same folder (opened once, so a concurrent save cannot swap it between the
        two reads); the weights must have the SHA-256 that ``config.json`` records (checkpoints of format
        version 1 record none and are loaded without that check) and finite values only.

        Raises:
            CheckpointError: the folder or a file is missing or unreadable, or ``directory`` is a file.
            CheckpointCorruptError: the weights are not those ``config.json`` was saved with (files of two
                different saves), or hold NaN or infinite values.
            CheckpointMismatchError: the stored kind is not ``cls``'s, the stored config does not parse, differs
                from ``expected_config``, or the tensors do not match the shapes the config implies.

        """
        from safetensors.torch import load as load_bytes

        path = Path(directory)
        config_bytes, weights_bytes = read_checkpoint_files(path, CONFIG_FILE, WEIGHTS_FILE)
        try:
            meta = json.loads(config_bytes)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise CheckpointError(f"{CONFIG_FILE} is not valid JSON: {exc}", path=str(path)) from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise CheckpointError(f"{CONFIG_FILE} is not a {FORMAT} checkpoint", path=str(path))
        version = meta.get("format_version")
        if version not in (1, FORMAT_VERSION):
            raise CheckpointError(
                f"{CONFIG_FILE} has format_version {version!r}; valid: 1, {FORMAT_VERSION}", path=str(path)
            )
        if weights_bytes is None:
            raise CheckpointError(f"no {WEIGHTS_FILE}", path=str(path))
        if version != 1:
            check_weights_hash(meta.get("weights_sha256"), weights_bytes, path, CONFIG_FILE, WEIGHTS_FILE)
        # every agent kind is registered: importing this module ran dexshare/agents/__init__.py first
        kind = meta.get("kind")
        target = AGENTS.get(str(kind)) if cls is Agent else cls
        if kind != target.kind:
            raise CheckpointMismatchError(
                f"checkpoint holds a {kind!r} agent; {target.__name__} loads kind {target.kind!r} "
                f"(valid kinds: {', '.join(AGENTS.names())}; Agent.load dispatches on the kind)",
                path=str(path),
            )
        try:
            config = from_mapping(target.config_cls, meta.get("config", {}), source=str(path / CONFIG_FILE))
        except ConfigError as exc:
            raise CheckpointMismatchError(f"stored config does not match {target.config_cls.__name__}: {exc}") from None
        if expected_config is not None and expected_config != config:
            diff = [
                f"{f.name}: stored {getattr(config, f.name)!r} != expected {getattr(expected_config, f.name)!r}"
                for f in dataclasses.fields(config)
                if getattr(config, f.name) != getattr(expected_config, f.name, None)
            ]
            raise CheckpointMismatchError("config does not match the expected one: " + "; ".join(diff), path=str(path))
        agent = target(config)
        for key in ("state_dim", "action_dim"):
            v = meta.get(key)
            if not isinstance(v, int) or v < 1:
                raise CheckpointMismatchError(f"{key} = {v!r} in {CONFIG_FILE}; expected an integer >= 1")
        agent.state_dim, agent.action_dim = meta["state_dim"], meta["action_dim"]
        try:
            tensors = load_bytes(weights_bytes)
        except Exception as exc:  # safetensors raises its own error types on a corrupt file
            raise CheckpointError(f"{WEIGHTS_FILE} is unreadable: {exc}", path=str(path)) from None
        check_finite_tensors(tensors, path, WEIGHTS_FILE)
        net = agent._build_net()
        expected = {f"net.{k}": tuple(v.shape) for k, v in net.state_dict().items()}
        if config.ema_decay > 0:
            expected |= {"ema." + k[4:]: v for k, v in list(expected.items())}
        stored = {k: tuple(v.shape) for k, v in tensors.items() if k.startswith(("net.", "ema."))}
        if stored != expected:
            missing = sorted(set(expected) - set(stored))
            extra = sorted(set(stored) - set(expected))
            wrong = sorted(k for k in set(stored) & set(expected) if stored[k] != expected[k])
            raise CheckpointMismatchError(
                "tensors do not match the network the config describes: "
                f"missing {missing[:6]}, unexpected {extra[:6]}, "
                + ", ".join(f"{k} stored {stored[k]} expected {expected[k]}" for k in wrong[:6]),
                path=str(path),
            )
        net.load_state_dict({k[4:]: v for k, v in tensors.items() if k.startswith("net.")})
        net.eval()
        agent._net = net
        if config.ema_decay > 0:
            ema = agent._copy_net(net)
            ema.load_state_dict({k[4:]: v for k, v in tensors.items() if k.startswith("ema.")})
            ema.eval()
            agent._ema = ema
        np_t = {k: v.numpy() for k, v in tensors.items() if k.startswith("norm.")}
        agent.state_norm = MinMaxNormalizer.from_tensors(np_t, "norm.state", agent.state_dim)
        agent.action_norm = MinMaxNormalizer.from_tensors(np_t, "norm.action", agent.action_dim)
        agent.action_bounds = read_box({k: v.double().numpy() for k, v in tensors.items()}, agent.action_dim, path)
        agent.rounds, agent.steps_trained = int(meta.get("rounds", 0)), int(meta.get("steps_trained", 0))
        agent._restore({k: v for k, v in tensors.items() if k.startswith("extra.")}, path)
        agent.version += 1
        return agent


def load_agent(directory: str | Path) -> Agent:
    """Load any agent checkpoint (dispatches on the kind stored in ``config.json``); see :meth:`Agent.load`.

    Raises:
        CheckpointError: ``directory`` is missing, a file, or not a readable checkpoint folder.
        CheckpointCorruptError: config and weights of different saves, or non-finite weights.
        CheckpointMismatchError: the config and the tensors disagree.

    """
    return Agent.load(directory)
