"""Collection with shared control and the joint-learning loop (the method's Algorithm 1).

One control step of :func:`collect_episodes`::

    out  = operator.act(obs, info)                  # the human action a_h (+ hand keypoints)
    γ    = ratio.gamma                              # the control-ratio policy (fixed, manual or adaptive)
    a_s  = blender.blend(a_h, obs, γ).action        # the executed, shared action
    obs, ..., info = task.step(a_s)
    ratio.update(a_h, a_s)

and every frame is recorded (``observation.state`` = the obs the action was chosen in, ``action`` = a_s,
``action.human`` = a_h, ``gamma`` = the effective γ of the blend, ``observation.hand_keypoints``); each
episode is committed atomically with ``success``, ``mode`` (``human``: the operator alone, γ = 0 at every
step; ``shared`` otherwise), ``operator`` and ``round``.

**Operator time and collection speed.** An attempt costs the operator ``steps / control_hz`` seconds of
teleoperation plus a reset time ``reset_time_s`` (default :data:`RESET_TIME_S` = 10 s: putting the scene
back and getting ready, paid once per attempt, successful or not). Collection speed is the number of
successful episodes per hour of that operator time::

    speed = successes / (Σ steps / control_hz + attempts · reset_time_s) · 3600   [episodes / h]

**Algorithm 1** (:class:`JointLearning`): round 0 collects N episodes at γ = 0 (the human alone) and trains the
agent (a :class:`~dexshare.agents.DiffusionAgent`) on the valid (successful) episodes; every next round collects
N episodes with the agent sharing control through the diffusion blender (fixed γ, or adaptive γ), and the
agent is fine-tuned on *all* valid episodes so far. Optionally, after every round's training the operator is
evaluated on held-out seeds at a sweep of γ (``eval_gammas``; γ = 0 is the unassisted baseline on the same
seeds, γ = 1 the agent alone).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, NoValidEpisodesError, UnknownChoiceError
from dexshare.learn.operators import LaggyPilot, NoisyPilot, Operator, OperatorAction

if TYPE_CHECKING:
    from dexshare.agents import DiffusionAgent
    from dexshare.blend import Blender, ControlRatio
    from dexshare.learn.dataset import DatasetWriter, DexshareDataset
    from dexshare.sim import Task

__all__ = [
    "AGENT_OBS_HORIZON",
    "EVAL_SEED_OFFSET",
    "GAMMA_MAPS",
    "OPERATORS",
    "RESET_TIME_S",
    "CollectionStats",
    "EpisodeRecord",
    "ExpertOperator",
    "JointLearning",
    "JointLearningConfig",
    "JointLearningResult",
    "RoundResult",
    "build_operator",
    "collect_episodes",
    "collection_speed",
    "evaluate",
    "make_ratio",
    "run_joint_learning",
    "summarize",
    "valid_training_data",
]

RESET_TIME_S = 10.0
"""Operator time charged per attempt for resetting the scene [s] (see the module docstring)."""

EVAL_SEED_OFFSET = 1_000_000
"""Evaluation episodes use task seeds ``EVAL_SEED_OFFSET + i``, disjoint from every collection seed."""

AGENT_OBS_HORIZON = 2
"""States the loop's diffusion agent is conditioned on by default (``DiffusionConfig.obs_horizon``), Diffusion
Policy's default. Measured with ``dexshare bench autonomy`` (README "Joint learning: results"): a default agent
fitted on 40 SimulatedHuman expert attempts of ``gripper_drawer`` acts alone with success 0.90 / 0.95 / 0.90 on
20 held-out seeds and 0.60 / 0.85 / 0.85 on the seeds of its own training episodes for 1 / 2 / 4 states; on
``hand_pick_place`` 0.10 / 0.10 / 0.40 held-out and 0.20 / 0.20 / 0.15 on its own seeds. Most differences are
within the spread of 20 attempts."""

GAMMA_MAPS = ("steps", "share")
"""How γ sets the diffusion blend's k (``JointLearningConfig.gamma_map``)."""

SHARE_TABLE_STATES = 20
"""Evenly spaced valid frames the ``share`` mapping measures the human's share on, after every training."""

ROUND_SEED_STRIDE = 10_000
"""Collection episode ``i`` of round ``r`` uses task seed ``seed + r * ROUND_SEED_STRIDE + i``."""


# ---------------------------------------------------------------------------------------------- operators
class ExpertOperator(Operator):
    """The task's scripted expert as an operator (a perfect, hand-less teleoperator; no keypoints).

    It plans from the privileged state in ``info`` and closes the loop on the commanded wrist pose, so under
    shared control it keeps pursuing the goal from wherever the shared action took the robot.
    """

    name = "expert"

    def __init__(self, task: Task) -> None:
        super().__init__(task.action_size)
        self.expert = task.make_expert()

    def _reset(self, seed: int | None) -> None:
        self.expert.reset()

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        action = self.expert.act(np.asarray(obs), dict(info))
        return OperatorAction(action, None, {"phase": self.expert.phase})


def action_bounds(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of a uniform random action in the task's action space (README "Actions").

    dp within ±max_dp, dr within ±max_dr/√3 per axis (so |dr| <= max_dr), fingers within the robot's joint
    limits (hand) or width in [0, 0.08] m (gripper).
    """
    spec = task.spec
    D = task.action_size
    dr = spec.max_dr / math.sqrt(3.0)
    lo = np.r_[np.full(3, -spec.max_dp), np.full(3, -dr)]
    hi = np.r_[np.full(3, spec.max_dp), np.full(3, dr)]
    if D == 7:
        return np.r_[lo, 0.0], np.r_[hi, 0.08]
    from dexshare.robot import load_robot

    robot = load_robot(spec.robot)
    return np.r_[lo, robot.lower[: D - 6]], np.r_[hi, robot.upper[: D - 6]]


def _noisy_expert(task: Task, *, skill: str = "novice", seed: int = 0) -> Operator:
    eps, p = NOISY_EXPERT_SKILLS[skill]
    low, high = action_bounds(task)
    return LaggyPilot(NoisyPilot(ExpertOperator(task), eps, low, high, seed=seed), p, seed=seed + 1)


def _simulated_human(task: Task, *, skill: str = "novice", seed: int = 0) -> Operator:
    try:
        from dexshare.learn import human
    except ImportError as exc:  # the SimulatedHuman layer is not installed in this checkout
        raise UnknownChoiceError(
            f"operator (simulated_human is not importable: {exc})", "simulated_human", ("expert", "noisy_expert")
        ) from None
    op: Operator = human.SimulatedHuman(task, skill=skill, seed=seed)
    return op


NOISY_EXPERT_SKILLS: dict[str, tuple[float, float]] = {"expert": (0.1, 0.1), "novice": (0.3, 0.3)}
"""skill -> (ε of :class:`NoisyPilot`, p of :class:`LaggyPilot`) of the ``noisy_expert`` operator."""

OPERATORS: dict[str, Callable[..., Operator]] = {
    "expert": lambda task, skill="expert", seed=0: ExpertOperator(task),
    "noisy_expert": _noisy_expert,
    "simulated_human": _simulated_human,
}
"""Operators the loop and the CLIs build by name: ``factory(task, skill=..., seed=...)``."""


def build_operator(name: str, task: Task, *, skill: str | None = None, seed: int = 0) -> Operator:
    """The operator ``name`` for ``task`` (``expert``, ``noisy_expert``, ``simulated_human``) at a skill level."""
    if name not in OPERATORS:
        raise UnknownChoiceError("operator", name, OPERATORS)
    if name == "noisy_expert" and skill is not None and skill not in NOISY_EXPERT_SKILLS:
        raise UnknownChoiceError("noisy_expert skill", skill, NOISY_EXPERT_SKILLS)
    kwargs: dict[str, Any] = {"seed": seed}
    if skill is not None:
        kwargs["skill"] = skill
    return OPERATORS[name](task, **kwargs)


# ---------------------------------------------------------------------------------------------- records
@dataclass(frozen=True)
class EpisodeRecord:
    """One attempt of :func:`collect_episodes`.

    Attributes:
        seed: the task (and operator) seed of the attempt.
        success: whether the task's goal was reached.
        steps: control steps taken.
        gamma_mean: mean effective γ over the steps.
        wall_s: wall time of the attempt [s] (simulation, operator and blending).
        operator_time_s: steps / control_hz + reset time [s].
        mode: ``human`` (γ = 0 at every step) or ``shared``.
        round: the joint-learning round.
        clipped_steps: steps whose shared action the task clipped to its bounds (``info["clipped"]``).
        dataset_index: the committed episode's index in the dataset, or None (not recorded).

    """

    seed: int
    success: bool
    steps: int
    gamma_mean: float
    wall_s: float
    operator_time_s: float
    mode: str
    round: int
    clipped_steps: int = 0
    dataset_index: int | None = None


def collection_speed(successes: int, total_steps: int, attempts: int, control_hz: float, reset_time_s: float) -> float:
    """Successful episodes per hour of operator time (steps at the control rate + a reset per attempt)."""
    if control_hz <= 0 or reset_time_s < 0:
        raise InvalidFieldError("control_hz / reset_time_s", (control_hz, reset_time_s), "control_hz > 0, reset >= 0")
    hours = (total_steps / control_hz + attempts * reset_time_s) / 3600.0
    return successes / hours if hours > 0 else 0.0


@dataclass(frozen=True)
class CollectionStats:
    """Summary of a set of attempts.

    Attributes:
        episodes: attempts.
        successes: successful attempts.
        success_rate: successes / episodes.
        horizon: mean steps of the successful attempts (None if none succeeded).
        collection_speed: successful episodes per hour of operator time.
        operator_time_s: total operator time [s].
        gamma_mean: mean effective γ over all steps.
        clipped_steps: steps whose action was clipped by the task.

    """

    episodes: int
    successes: int
    success_rate: float
    horizon: float | None
    collection_speed: float
    operator_time_s: float
    gamma_mean: float
    clipped_steps: int

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


def summarize(
    records: Sequence[EpisodeRecord], control_hz: float, reset_time_s: float = RESET_TIME_S
) -> CollectionStats:
    """The :class:`CollectionStats` of ``records``."""
    n = len(records)
    wins = [r for r in records if r.success]
    steps = sum(r.steps for r in records)
    return CollectionStats(
        episodes=n,
        successes=len(wins),
        success_rate=len(wins) / n if n else 0.0,
        horizon=float(np.mean([r.steps for r in wins])) if wins else None,
        collection_speed=collection_speed(len(wins), steps, n, control_hz, reset_time_s),
        operator_time_s=steps / control_hz + n * reset_time_s,
        gamma_mean=float(sum(r.gamma_mean * r.steps for r in records) / steps) if steps else 0.0,
        clipped_steps=sum(r.clipped_steps for r in records),
    )


# ---------------------------------------------------------------------------------------------- collection
def _progress(total: int, desc: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ep", disable=not enabled, leave=False, dynamic_ncols=True)


def collect_episodes(
    task: Task,
    operator: Operator,
    blender: Blender,
    ratio: ControlRatio,
    n: int,
    *,
    writer: DatasetWriter | None = None,
    mode: str | None = None,
    round: int = 0,
    seed: int = 0,
    seeds: Sequence[int] | None = None,
    reset_time_s: float = RESET_TIME_S,
    operator_name: str | None = None,
    task_description: str | None = None,
    until_successes: int | None = None,
    progress: bool = True,
    desc: str = "collect",
) -> list[EpisodeRecord]:
    """Run ``n`` attempts of operator + blender on ``task``; record them into ``writer`` if given.

    Args:
        task: the simulated task.
        operator: the source of a_h.
        blender: mixes a_h with the agent's action (:class:`~dexshare.blend.IdentityBlender` for the human alone).
        ratio: the control-ratio policy giving γ at every step (updated with (a_h, a_s) after each step).
        n: attempts (with ``until_successes``: the most attempts).
        writer: the dataset to commit every attempt to (successful or not; ``success`` says which).
        mode: the episodes' mode; default ``human`` if γ was 0 at every step of the episode, else ``shared``.
        round: the joint-learning round stored with each episode.
        seed: attempt ``i`` uses task / operator seed ``seed + i`` (unless ``seeds`` is given).
        seeds: explicit seeds, one per attempt (overrides ``seed``; ``n`` must not exceed its length).
        reset_time_s: operator time charged per attempt for the reset [s].
        operator_name: the name stored with each episode (default ``operator.name``).
        task_description: the LeRobot task string (default the task's description).
        until_successes: stop as soon as this many attempts have succeeded.
        progress: a tqdm bar on stderr.
        desc: the bar's label.

    Returns:
        One :class:`EpisodeRecord` per attempt, in order.

    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise InvalidFieldError("n", n, "an integer >= 0 (attempts)")
    if mode is not None and mode not in ("human", "shared"):
        raise UnknownChoiceError("episode mode", mode, ("human", "shared"))
    if seeds is not None:
        if len(seeds) < n:
            raise InvalidFieldError("seeds", f"{len(seeds)} seeds", f"at least n = {n} seeds")
        seed_list = [int(s) for s in seeds[:n]]
    else:
        seed_list = [seed + i for i in range(n)]
    if blender.action_dim is not None and blender.action_dim != task.action_size:
        raise InvalidFieldError("blender", f"action_dim {blender.action_dim}", f"action_dim {task.action_size}")
    if operator.action_dim != task.action_size:
        raise InvalidFieldError("operator", f"action_dim {operator.action_dim}", f"action_dim {task.action_size}")
    description = task_description or task.spec.description
    name = operator_name or operator.name
    records: list[EpisodeRecord] = []
    wins = 0
    bar = _progress(n if until_successes is None else until_successes, desc, progress)
    try:
        for s in seed_list:
            if until_successes is not None and wins >= until_successes:
                break
            rec = _one_episode(task, operator, blender, ratio, s, writer, mode, round, reset_time_s, name, description)
            records.append(rec)
            wins += rec.success
            bar.set_postfix(success=f"{wins}/{len(records)}", refresh=False)
            if until_successes is None or rec.success:
                bar.update(1)
    finally:
        bar.close()
    return records


def _one_episode(
    task: Task,
    operator: Operator,
    blender: Blender,
    ratio: ControlRatio,
    seed: int,
    writer: DatasetWriter | None,
    mode: str | None,
    rnd: int,
    reset_time_s: float,
    operator_name: str,
    description: str,
) -> EpisodeRecord:
    t0 = time.perf_counter()
    obs, info = task.reset(seed=seed)
    operator.reset(seed)
    blender.reset()
    ratio.reset()
    rng = np.random.default_rng([seed, 7])
    gammas: list[float] = []
    clipped = 0
    steps = 0
    while True:
        out = operator.act(obs, info)
        res = blender.blend(out.action, obs, ratio.gamma, rng=rng)
        a_s = np.asarray(res.action, dtype=np.float64)
        g = float(res.gamma)
        if writer is not None:
            writer.add_frame(
                {
                    "observation.state": obs,
                    "action": a_s,
                    "action.human": out.action,
                    "gamma": g,
                    "observation.hand_keypoints": out.hand_keypoints,
                }
            )
        obs, _, terminated, truncated, info = task.step(a_s)
        ratio.update(out.action, a_s)
        gammas.append(g)
        clipped += bool(info.get("clipped"))
        steps += 1
        if terminated or truncated:
            break
    success = bool(info["success"])
    ep_mode = mode or ("human" if max(gammas) == 0.0 else "shared")
    g_mean = float(np.mean(gammas))
    index = None
    if writer is not None:
        rec = writer.end_episode(
            task=description,
            success=success,
            mode=ep_mode,
            operator=operator_name,
            round=rnd,
            extra={"seed": seed, "gamma_mean": g_mean, "clipped_steps": clipped, "blender": blender.name},
        )
        index = rec.index
    return EpisodeRecord(
        seed=seed,
        success=success,
        steps=steps,
        gamma_mean=g_mean,
        wall_s=time.perf_counter() - t0,
        operator_time_s=steps / float(task.spec.control_hz) + reset_time_s,
        mode=ep_mode,
        round=rnd,
        clipped_steps=clipped,
        dataset_index=index,
    )


def make_ratio(gamma: float | str, agent: DiffusionAgent | None = None, action_dim: int | None = None) -> ControlRatio:
    """A control-ratio policy: a number -> :class:`FixedRatio`; ``"auto"`` -> :class:`AdaptiveRatio`.

    The adaptive policy measures the angle between a_h and a_s in units of the agent's action normaliser
    (half-range per component), so metres, radians and joint angles weigh comparably.
    """
    from dexshare.blend import AdaptiveRatio, FixedRatio

    if isinstance(gamma, str):
        if gamma != "auto":
            try:
                return FixedRatio(float(gamma))
            except ValueError:
                raise UnknownChoiceError("gamma", gamma, ("a number in [0, 1]", "auto")) from None
        scale = None
        if agent is not None and agent.action_norm is not None:
            scale = np.maximum(np.asarray(agent.action_norm.scale, dtype=np.float64).reshape(-1), 1e-6)
        return AdaptiveRatio(0.5, smoothing=0.5, scale=scale)
    return FixedRatio(float(gamma))


def evaluate(
    task: Task,
    operator: Operator,
    blender: Blender,
    gamma: float | str,
    n: int,
    *,
    agent: DiffusionAgent | None = None,
    reset_time_s: float = RESET_TIME_S,
    progress: bool = True,
    desc: str = "eval",
) -> CollectionStats:
    """Success, horizon and collection speed of ``n`` unrecorded attempts on the held-out evaluation seeds."""
    seeds = [EVAL_SEED_OFFSET + i for i in range(n)]
    records = collect_episodes(
        task,
        operator,
        blender,
        make_ratio(gamma, agent),
        n,
        seeds=seeds,
        reset_time_s=reset_time_s,
        progress=progress,
        desc=desc,
    )
    return summarize(records, task.spec.control_hz, reset_time_s)


def valid_training_data(
    dataset: DexshareDataset, episodes: Sequence[int] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """(states (N, S), executed actions (N, D), episode_ends (E,), episode indices) of the successful episodes.

    ``episodes`` restricts the choice to those indices (default: every episode). Raises
    :class:`~dexshare.errors.NoValidEpisodesError` if none is successful.
    """
    chosen = set(range(dataset.num_episodes) if episodes is None else episodes)
    valid = [i for i in dataset.select(success=True) if i in chosen]
    if not valid:
        raise NoValidEpisodesError(str(dataset.root), dataset.num_episodes)
    data = dataset.frames(valid, ["observation.state", "action"])
    lengths = [dataset.episodes[i].length for i in valid]
    return data["observation.state"], data["action"], np.cumsum(lengths).astype(np.int64), valid


# ---------------------------------------------------------------------------------------------- Algorithm 1
@dataclass(frozen=True)
class JointLearningConfig:
    """Settings of :class:`JointLearning` (the method's Algorithm 1).

    Attributes:
        task: the simulated task's name.
        operator: ``expert``, ``noisy_expert`` or ``simulated_human`` (:data:`OPERATORS`).
        skill: the operator's skill level (None: the operator's default).
        rounds: rounds in all, round 0 (γ = 0) included (>= 1).
        episodes: attempts per round (N).
        gamma: γ of the assisted rounds: a number in (0, 1], or ``"auto"`` (:class:`AdaptiveRatio`).
        reset_time_s: operator time per attempt for the reset [s].
        train_steps: optimisation steps of the first fit (0: the agent config's default, 10000).
        finetune_steps: optimisation steps of every fine-tune (0: the agent config's default, 2000).
        eval_gammas: γ values at which the operator is evaluated after every round's training (may be empty).
        eval_episodes: attempts per evaluated γ (held-out seeds, the same for every γ and round).
        eval_every_round: evaluate after every round (True) or after the final round only (False).
        seed: base seed of tasks, operators and the agent.
        horizon: the task's episode limit (0: the task's default).
        agent_seed: seed of the agent's weights and batches.
        obs_horizon: states the agent is conditioned on (the current one and the T - 1 before it;
            :data:`AGENT_OBS_HORIZON` by default, see there).
        agent_hidden: width of the agent's denoiser MLP (0: the agent config's default, 128). The README's
            "Joint learning: results" measures 256 with 40,000 fit steps on the hand tasks.
        gamma_map: how γ sets the diffusion blend's k: ``steps`` (the method's k = round(γ K)) or ``share``
            (after every training, the human's share at every k is measured on the valid episodes,
            :func:`~dexshare.blend.influence.share_table`, and k is the step that leaves the human 1 − γ).

    """

    task: str = "gripper_drawer"
    operator: str = "noisy_expert"
    skill: str | None = None
    rounds: int = 3
    episodes: int = 10
    gamma: float | str = 0.5
    reset_time_s: float = RESET_TIME_S
    train_steps: int = 0
    finetune_steps: int = 0
    eval_gammas: tuple[float, ...] = ()
    eval_episodes: int = 0
    eval_every_round: bool = True
    seed: int = 0
    horizon: int = 0
    agent_seed: int = 0
    obs_horizon: int = AGENT_OBS_HORIZON
    agent_hidden: int = 0
    gamma_map: str = "steps"

    def __post_init__(self) -> None:
        if self.operator not in OPERATORS:
            raise UnknownChoiceError("operator", self.operator, OPERATORS)
        if self.gamma_map not in GAMMA_MAPS:
            raise UnknownChoiceError("gamma_map", self.gamma_map, GAMMA_MAPS)
        for name, lo in (("rounds", 1), ("episodes", 1), ("train_steps", 0), ("finetune_steps", 0), ("obs_horizon", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InvalidFieldError(name, v, f"an integer >= {lo}")
        for name in ("eval_episodes", "horizon", "seed", "agent_seed", "agent_hidden"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidFieldError(name, v, "an integer >= 0")
        if isinstance(self.gamma, str):
            if self.gamma != "auto":
                raise UnknownChoiceError("gamma", self.gamma, ("a number in (0, 1]", "auto"))
        elif isinstance(self.gamma, bool) or not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma <= 1.0):
            raise InvalidFieldError("gamma", self.gamma, "a number in (0, 1] or 'auto'")
        if not (isinstance(self.reset_time_s, (int, float)) and self.reset_time_s >= 0):
            raise InvalidFieldError("reset_time_s", self.reset_time_s, "a time >= 0 [s]")
        gammas = tuple(self.eval_gammas)
        if any(isinstance(g, bool) or not isinstance(g, (int, float)) or not 0.0 <= g <= 1.0 for g in gammas):
            raise InvalidFieldError("eval_gammas", self.eval_gammas, "numbers in [0, 1]")
        object.__setattr__(self, "eval_gammas", tuple(float(g) for g in gammas))
        if gammas and self.eval_episodes < 1:
            raise InvalidFieldError("eval_episodes", self.eval_episodes, "an integer >= 1 when eval_gammas is given")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        d = asdict(self)
        d["eval_gammas"] = list(self.eval_gammas)
        return d


@dataclass(frozen=True)
class RoundResult:
    """What one round of :class:`JointLearning` did.

    Attributes:
        round: 0, 1, ...
        gamma: the round's γ (0 for round 0; a number or ``"auto"``).
        assisted: whether the agent shared control (False in round 0, and while no agent was trained yet).
        collection: statistics of the round's attempts.
        valid_episodes: successful episodes in the dataset after the round (the training set).
        train: the fit / fine-tune of the round (steps, samples, episodes, losses, wall time), or None.
        eval: ``{γ: stats}`` of the evaluation after the round's training (empty if not asked).
        notes: what did not go to plan (e.g. no valid episode yet: no training).

    """

    round: int
    gamma: float | str
    assisted: bool
    collection: CollectionStats
    valid_episodes: int
    train: Mapping[str, Any] | None
    eval: Mapping[float | str, CollectionStats] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (eval keys as strings)."""
        return {
            "round": self.round,
            "gamma": self.gamma,
            "assisted": self.assisted,
            "collection": self.collection.to_dict(),
            "valid_episodes": self.valid_episodes,
            "train": None if self.train is None else dict(self.train),
            "eval": {_key(g): s.to_dict() for g, s in self.eval.items()},
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class JointLearningResult:
    """The outcome of :meth:`JointLearning.run`: per-round results, where the dataset and checkpoint are."""

    config: JointLearningConfig
    rounds: tuple[RoundResult, ...]
    dataset: str
    checkpoint: str | None
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "config": self.config.to_dict(),
            "rounds": [r.to_dict() for r in self.rounds],
            "dataset": self.dataset,
            "checkpoint": self.checkpoint,
            "wall_s": self.wall_s,
        }


def _key(gamma: float | str) -> str:
    return gamma if isinstance(gamma, str) else f"{gamma:g}"


def _train_summary(result: Any, kind: str) -> dict[str, Any]:
    return {
        "kind": kind,
        "steps": result.steps,
        "samples": result.samples,
        "episodes": result.episodes,
        "loss_first": result.loss_first,
        "loss_last": result.loss_last,
        "wall_s": result.wall_s,
    }


class JointLearning:
    """The method's Algorithm 1 on a simulated task, recording into a LeRobot v3.0 dataset.

    Args:
        config: the settings.
        out: the run folder: the dataset goes to ``out/dataset``, the agent checkpoint to ``out/agent``.
        progress: tqdm bars on stderr.
        log: a callable taking one line of text per event (default: nothing).

    """

    def __init__(
        self,
        config: JointLearningConfig,
        out: str | Path,
        *,
        progress: bool = True,
        log: Callable[[str], None] | None = None,
    ) -> None:
        from dexshare.sim import make

        self.config = config
        self.out = Path(out)
        self.progress = progress
        self.log = log or (lambda line: None)
        self.task = make(config.task, horizon=config.horizon)
        self.operator = build_operator(config.operator, self.task, skill=config.skill, seed=config.seed)
        self.operator_name = config.operator + (f":{config.skill}" if config.skill else "")
        self.agent: DiffusionAgent | None = None
        self._share: np.ndarray | None = None  # the human's share at every k (gamma_map="share")

    @property
    def dataset_dir(self) -> Path:
        """``out/dataset``."""
        return self.out / "dataset"

    @property
    def checkpoint_dir(self) -> Path:
        """``out/agent``."""
        return self.out / "agent"

    def _writer(self) -> DatasetWriter:
        from dexshare.learn.dataset import DatasetWriter
        from dexshare.learn.lerobot_format import dexshare_features

        spec = self.task.spec
        features = dexshare_features(self.task.obs_size, self.task.action_size)
        return DatasetWriter(self.dataset_dir, fps=round(spec.control_hz), features=features, robot_type=spec.robot)

    def _train(self, rnd: int) -> tuple[dict[str, Any] | None, int, list[str]]:
        from dexshare.agents import DiffusionAgent, DiffusionConfig
        from dexshare.learn.dataset import DexshareDataset

        cfg = self.config
        ds = DexshareDataset(self.dataset_dir)
        try:
            s, a, ends, valid = valid_training_data(ds)
        except NoValidEpisodesError:
            return None, 0, [f"round {rnd}: no valid (successful) episode yet, the agent is not trained"]
        if len(s) < 2:
            return None, len(valid), [f"round {rnd}: {len(s)} frame(s) of valid data, the agent is not trained"]
        if self.agent is None:
            agent_cfg = DiffusionConfig(
                seed=cfg.agent_seed, obs_horizon=cfg.obs_horizon, hidden=cfg.agent_hidden or DiffusionConfig.hidden
            )
            agent = DiffusionAgent(agent_cfg)
            res = agent.fit(s, a, ends, steps=cfg.train_steps or None)
            self.agent = agent
            summary = _train_summary(res, "fit")
        else:
            res = self.agent.finetune(s, a, ends, steps=cfg.finetune_steps or None)
            summary = _train_summary(res, "finetune") | {k: float(v) for k, v in res.info.items()}
        self.agent.save(self.checkpoint_dir)
        if cfg.gamma_map == "share":
            from dexshare.blend import DiffusionBlender
            from dexshare.blend.influence import share_table

            human = ds.frames(valid, ["action.human"])["action.human"]
            idx = np.linspace(0, len(s) - 1, min(SHARE_TABLE_STATES, len(s))).round().astype(int)
            self._share = share_table(DiffusionBlender(self.agent), s[idx], human[idx])
            summary["share_table"] = [round(float(x), 4) for x in self._share]
        self.log(
            f"round {rnd}: {summary['kind']} on {len(valid)} valid episodes ({len(s)} frames), "
            f"{summary['steps']} steps, loss {summary['loss_first']:.3f} -> {summary['loss_last']:.3f}"
        )
        return summary, len(valid), []

    def _blender(self, gamma: float | str) -> tuple[Blender, ControlRatio]:
        from dexshare.blend import DiffusionBlender, FixedRatio, IdentityBlender

        if self.agent is None:
            return IdentityBlender(self.task.action_size), FixedRatio(0.0)
        return DiffusionBlender(self.agent, share_table=self._share), make_ratio(gamma, self.agent)

    def evaluate(self, gamma: float | str, n: int, *, desc: str = "eval") -> CollectionStats:
        """The operator on ``n`` held-out seeds at γ (a number or ``"auto"``).

        γ = 0 is the operator alone through :class:`~dexshare.blend.IdentityBlender` (so a_s = a_h exactly);
        raises :class:`~dexshare.errors.NoValidEpisodesError` for γ > 0 before any agent was trained.
        """
        from dexshare.blend import IdentityBlender

        g: float | str = gamma
        if gamma == 0.0:
            blender: Blender = IdentityBlender(self.task.action_size)
        elif self.agent is None:
            raise NoValidEpisodesError(str(self.dataset_dir), 0)
        else:
            blender = self._blender(gamma)[0]
        return evaluate(
            self.task,
            self.operator,
            blender,
            g,
            n,
            agent=self.agent,
            reset_time_s=self.config.reset_time_s,
            progress=self.progress,
            desc=desc,
        )

    def run(self) -> JointLearningResult:
        """Run every round; return the per-round results (the dataset and checkpoint are on disk)."""
        cfg = self.config
        t0 = time.perf_counter()
        results: list[RoundResult] = []
        hz = self.task.spec.control_hz
        writer = self._writer()
        try:
            for rnd in range(cfg.rounds):
                notes: list[str] = []
                gamma: float | str = 0.0 if rnd == 0 else cfg.gamma
                if rnd > 0 and self.agent is None:
                    notes.append(f"round {rnd}: no agent yet, collected at gamma = 0 (the operator alone)")
                    gamma = 0.0
                blender, ratio = self._blender(gamma) if rnd > 0 else self._blender_none()
                assisted = rnd > 0 and self.agent is not None
                records = collect_episodes(
                    self.task,
                    self.operator,
                    blender,
                    ratio,
                    cfg.episodes,
                    writer=writer,
                    round=rnd,
                    seed=cfg.seed + rnd * ROUND_SEED_STRIDE,
                    reset_time_s=cfg.reset_time_s,
                    operator_name=self.operator_name,
                    progress=self.progress,
                    desc=f"round {rnd} collect (gamma={gamma})",
                )
                stats = summarize(records, hz, cfg.reset_time_s)
                self.log(
                    f"round {rnd}: gamma={gamma} success {stats.successes}/{stats.episodes}, "
                    f"horizon {stats.horizon}, speed {stats.collection_speed:.1f} ep/h"
                )
                train, n_valid, train_notes = self._train(rnd)
                notes += train_notes
                evals: dict[float | str, CollectionStats] = {}
                evaluated = cfg.eval_every_round or rnd == cfg.rounds - 1
                sweep: list[float | str] = [*cfg.eval_gammas, *(["auto"] if cfg.gamma == "auto" else [])]
                for g in sweep if evaluated and cfg.eval_gammas else ():
                    if g != 0.0 and self.agent is None:
                        notes.append(f"round {rnd}: no agent, gamma = {g} not evaluated")
                        continue
                    evals[g] = self.evaluate(g, cfg.eval_episodes, desc=f"round {rnd} eval gamma={g}")
                results.append(
                    RoundResult(
                        round=rnd,
                        gamma=gamma,
                        assisted=assisted,
                        collection=stats,
                        valid_episodes=n_valid,
                        train=train,
                        eval=evals,
                        notes=tuple(notes),
                    )
                )
        finally:
            writer.close()
        return JointLearningResult(
            config=cfg,
            rounds=tuple(results),
            dataset=str(self.dataset_dir),
            checkpoint=str(self.checkpoint_dir) if self.agent is not None else None,
            wall_s=time.perf_counter() - t0,
        )

    def _blender_none(self) -> tuple[Blender, ControlRatio]:
        from dexshare.blend import FixedRatio, IdentityBlender

        return IdentityBlender(self.task.action_size), FixedRatio(0.0)


def run_joint_learning(
    config: JointLearningConfig, out: str | Path, *, progress: bool = True, log: Callable[[str], None] | None = None
) -> JointLearningResult:
    """Run Algorithm 1 with ``config`` into the run folder ``out`` (see :class:`JointLearning`)."""
    return JointLearning(config, out, progress=progress, log=log).run()
