"""Collection with shared control: one seeded attempt after another, recorded into a dataset.

One control step of :func:`collect_episodes`::

    out  = operator.act(obs, info)                  # the human action a_h (+ hand keypoints)
    γ    = ratio.gamma                              # the control-ratio policy (fixed, manual or adaptive)
    a_s  = blender.blend(a_h, obs, γ).action        # the executed, shared action
    obs, ..., info = task.step(a_s)
    ratio.update(a_h, a_s)

and every frame is recorded (``observation.state`` = the obs the action was chosen in, ``action`` = a_s,
``action.human`` = a_h, ``gamma`` = the effective γ of the blend, ``observation.hand_keypoints``); each
episode is committed atomically with ``success``, ``mode`` (``human``: the operator alone, γ = 0 at every
step; ``shared`` otherwise), ``operator`` and ``round``. An operator that refuses the scene as outside its task
(:class:`~dexshare.errors.ExpertInputError`, e.g. the object fell off the table) ends the attempt as a failure
(``extra["left_the_task"]``); on the very first step the error propagates.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import (
    ArbitrationModelError,
    ExpertInputError,
    InvalidFieldError,
    NoValidEpisodesError,
    PriorDatasetError,
    UnknownChoiceError,
)
from dexshare.learn.metrics import RESET_TIME_S, CollectionStats, EpisodeRecord, summarize
from dexshare.operators.base import Operator

if TYPE_CHECKING:
    from dexshare.agents import DiffusionAgent
    from dexshare.blend import Blender, ControlRatio, OutcomeSchedule
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.datasets.writer import DatasetWriter
    from dexshare.sim import Task

__all__ = [
    "ARBITRATIONS",
    "ASSIST_CONSENSUS",
    "DEFAULT_ASSIST",
    "EVAL_SEED_OFFSET",
    "PRIOR_SEED_OFFSET",
    "SEED_SETS",
    "collect_demonstrations",
    "collect_episodes",
    "collect_prior",
    "evaluate",
    "make_assist",
    "make_ratio",
    "prior_training_data",
    "seed_offset",
    "valid_training_data",
]

ARBITRATIONS = ("auto", "confidence", "outcome")
"""The γ settings that are not a number: the adaptive ratio, the confidence-reading blender, and the loop's
outcome schedule (:class:`~dexshare.blend.OutcomeSchedule`, γ per attempt from the loop's labelled attempts)."""

DEFAULT_ASSIST = "outcome"
"""The default γ setting of the assisted rounds (the loop, the study, downstream and ``dexshare demo``): the
:class:`~dexshare.blend.OutcomeSchedule`, γ per attempt from the loop's own labelled attempts. Chosen on the
calibration seeds (``dexshare study --gamma outcome --seed-set calibration``, the ``study-cal-outcome-*`` results
in ``docs/results.md``) by a rule set before their figures were read: the typical operator gains and the expert
loses at most 0.05 on a task where the agent is fair (``gripper_drawer``) and on one where it is weak
(``hand_hammer``), and the typical operator gains at least 0.15 on one of them. ``"confidence"`` (the
:class:`~dexshare.blend.ConfidenceBlender`), ``"auto"`` (the method's adaptive γ) and fixed γ stay available."""

PRIOR_SEED_OFFSET = 3_000_000
"""Prior demonstration ``i`` of :func:`collect_prior` uses task seed ``PRIOR_SEED_OFFSET + seed + i``, disjoint from
the loop's rounds (``seed + r * ROUND_SEED_STRIDE + i``), the evaluations' and the operator calibration's seeds."""

ASSIST_CONSENSUS = 8
"""Samples per blended step of the assisted setting (:func:`make_assist`; the blenders' ``consensus``: every step
is blended this many times and the medoid executed). Chosen on the calibration seeds with ``dexshare bench assist
--seed-set calibration`` (the ``*8`` consensus arms against single blends); the figures are in ``docs/results.md``."""

EVAL_SEED_OFFSET = 1_000_000
"""Evaluation episodes use task seeds ``EVAL_SEED_OFFSET + i``, disjoint from every collection seed."""

SEED_SETS = ("heldout", "calibration")
"""The evaluation seed sets: the held-out seeds (``EVAL_SEED_OFFSET + i``, where every reported figure comes
from), or the calibration seeds (``CALIBRATION_SEED_OFFSET + i``, disjoint from them: to choose a setting on)."""


def seed_offset(seed_set: str) -> int:
    """The first task seed of an evaluation seed set (:data:`SEED_SETS`)."""
    from dexshare.operators.calibration import CALIBRATION_SEED_OFFSET

    if seed_set not in SEED_SETS:
        raise UnknownChoiceError("seed set", seed_set, SEED_SETS)
    return EVAL_SEED_OFFSET if seed_set == "heldout" else CALIBRATION_SEED_OFFSET


def _progress(total: int, desc: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ep", disable=not enabled, leave=False, dynamic_ncols=True)


def task_writer(task: Task, root: str | Path) -> DatasetWriter:
    """A :class:`~dexshare.datasets.writer.DatasetWriter` at ``root`` for episodes of ``task``.

    Its fps is the task's control rate, its features the dexshare features of the task's obs and action sizes
    (:func:`~dexshare.datasets.lerobot_format.dexshare_features`), its robot type the task's robot.
    """
    from dexshare.datasets.lerobot_format import dexshare_features
    from dexshare.datasets.writer import DatasetWriter

    spec = task.spec
    features = dexshare_features(task.obs_size, task.action_size)
    return DatasetWriter(root, fps=round(spec.control_hz), features=features, robot_type=spec.robot)


def collect_episodes(
    task: Task,
    operator: Operator,
    blender: Blender,
    ratio: ControlRatio,
    n: int,
    *,
    writer: DatasetWriter | None = None,
    mode: str | None = None,
    round_index: int = 0,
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
        round_index: the joint-learning round stored with each episode.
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
    if isinstance(round_index, bool) or not isinstance(round_index, int) or round_index < 0:
        raise InvalidFieldError("round_index", round_index, "an integer >= 0 (the joint-learning round)")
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
            rec = _one_episode(
                task, operator, blender, ratio, s, writer, mode, round_index, reset_time_s, name, description
            )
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
    requested: list[float] = []
    clipped = 0
    steps = 0
    left = False
    while True:
        try:
            out = operator.act(obs, info)
        except ExpertInputError:
            if steps == 0:
                raise
            left = True  # the scene left the task (e.g. an object fell off the table): the attempt failed
            break
        requested.append(float(ratio.gamma))
        res = blender.blend(out.action, obs, requested[-1], rng=rng)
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
    success = bool(info["success"]) and not left
    ratio.end_episode(success)
    ep_mode = mode or ("human" if max(gammas) == 0.0 else "shared")
    g_mean = float(np.mean(gammas))
    index = None
    if writer is not None:
        rec = writer.end_episode(
            task=description,
            success=success,
            mode=ep_mode,
            operator=operator_name,
            round_index=rnd,
            extra={
                "seed": seed,
                "gamma_mean": g_mean,
                "gamma_requested_mean": float(np.mean(requested)),
                "clipped_steps": clipped,
                "blender": blender.name,
                "left_the_task": left,
            },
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

    ``"confidence"`` -> ``FixedRatio(1.0)``: the ceiling of the :class:`~dexshare.blend.ConfidenceBlender`, which
    chooses each step's share itself (see :func:`make_assist`).

    The adaptive policy measures the angle between a_h and a_s in units of the agent's action normaliser
    (half-range per component), so metres, radians and joint angles weigh comparably.
    """
    from dexshare.blend import AdaptiveRatio, FixedRatio

    if gamma == "confidence":
        return FixedRatio(1.0)
    if gamma == "outcome":
        raise ArbitrationModelError(
            "outcome",
            "the outcome schedule is learned from a loop's own attempts, and none was given",
            expected="the schedule of a JointLearning run (make_assist(..., schedule=...)) or a number, 'auto', "
            "'confidence'",
        )
    if isinstance(gamma, str):
        if gamma != "auto":
            try:
                return FixedRatio(float(gamma))
            except ValueError:
                raise UnknownChoiceError("gamma", gamma, ("a number in [0, 1]", *ARBITRATIONS)) from None
        scale = None
        if agent is not None and agent.action_norm is not None:
            scale = np.maximum(np.asarray(agent.action_norm.scale, dtype=np.float64).reshape(-1), 1e-6)
        return AdaptiveRatio(0.5, smoothing=0.5, scale=scale)
    return FixedRatio(float(gamma))


def make_assist(
    gamma: float | str,
    agent: DiffusionAgent,
    *,
    share_table: np.ndarray | None = None,
    consensus: int = ASSIST_CONSENSUS,
    schedule: OutcomeSchedule | None = None,
) -> tuple[Blender, ControlRatio]:
    """The blender and control-ratio policy of an assisted γ with a diffusion agent.

    ``"confidence"``: a :class:`~dexshare.blend.ConfidenceBlender` under ``FixedRatio(1.0)``; ``"outcome"``: a
    :class:`~dexshare.blend.DiffusionBlender` under ``schedule`` (required: the loop's
    :class:`~dexshare.blend.OutcomeSchedule`); a number or ``"auto"``: a :class:`~dexshare.blend.DiffusionBlender`
    under :func:`make_ratio`. ``share_table``: the ``share`` map of k (:class:`~dexshare.blend.DiffusionBlender`);
    ``consensus``: the blender's samples per step.
    """
    from dexshare.blend import ConfidenceBlender, DiffusionBlender

    if gamma == "outcome":  # without the loop's schedule, make_ratio refuses "outcome" by name
        ratio = schedule if schedule is not None else make_ratio(gamma)
        return DiffusionBlender(agent, share_table=share_table, consensus=consensus), ratio
    if gamma == "confidence":
        return ConfidenceBlender(agent, share_table=share_table, consensus=consensus), make_ratio(gamma, agent)
    return DiffusionBlender(agent, share_table=share_table, consensus=consensus), make_ratio(gamma, agent)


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
    seed_offset: int = EVAL_SEED_OFFSET,
) -> CollectionStats:
    """Success, horizon and collection speed of ``n`` unrecorded attempts on seeds ``seed_offset + i``.

    The default offset is the held-out evaluation seeds' (:data:`EVAL_SEED_OFFSET`); the calibration seeds'
    (:data:`~dexshare.operators.calibration.CALIBRATION_SEED_OFFSET`) serve to choose a setting on.
    """
    seeds = [seed_offset + i for i in range(n)]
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
    dataset: DexshareDataset, episodes: Sequence[int] | None = None, *, successful_only: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """(states (N, S), executed actions (N, D), episode_ends (E,), episode indices) of the successful episodes.

    ``episodes`` restricts the choice to those indices (default: every episode); ``successful_only=False`` takes
    every chosen episode, labelled or not (``lerobot-record`` labels none). Raises
    :class:`~dexshare.errors.NoValidEpisodesError` if none is successful.
    """
    chosen = set(range(dataset.num_episodes) if episodes is None else episodes)
    pool = dataset.select(success=True) if successful_only else range(dataset.num_episodes)
    valid = [i for i in pool if i in chosen]
    if not valid:
        raise NoValidEpisodesError(str(dataset.root), dataset.num_episodes)
    data = dataset.frames(valid, ["observation.state", "action"])
    lengths = [dataset.episodes[i].length for i in valid]
    return data["observation.state"], data["action"], np.cumsum(lengths).astype(np.int64), valid


def collect_demonstrations(
    task: Task,
    operator: Operator,
    n: int,
    root: str | Path,
    *,
    max_attempts: int = 0,
    seed: int = 0,
    operator_name: str | None = None,
    progress: bool = True,
) -> list[EpisodeRecord]:
    """Record attempts of ``operator`` alone (γ = 0) into a new dataset at ``root`` until ``n`` have succeeded.

    At most ``max_attempts`` attempts (0: 3 x ``n``), attempt ``i`` seeded ``seed + i``; every attempt is
    committed, ``success`` saying which count. Raises :class:`~dexshare.errors.NoValidEpisodesError` (after
    recording) if none succeeded, and :class:`~dexshare.errors.InvalidFieldError` for ``n`` < 1 before any work.
    """
    from dexshare.blend import FixedRatio, IdentityBlender

    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidFieldError("n", n, "an integer >= 1 (successful demonstrations)")
    with task_writer(task, root) as writer:
        records = collect_episodes(
            task,
            operator,
            IdentityBlender(task.action_size),
            FixedRatio(0.0),
            max_attempts or 3 * n,
            writer=writer,
            seed=seed,
            until_successes=n,
            operator_name=operator_name,
            progress=progress,
            desc="demonstrations",
        )
    if not any(r.success for r in records):
        raise NoValidEpisodesError(str(root), len(records))
    return records


def collect_prior(
    task_name: str, operator: str, skill: str | None, n: int, root: str | Path, *, seed: int = 0, progress: bool = True
) -> list[EpisodeRecord]:
    """A loop's prior demonstrations: :func:`collect_demonstrations` of the registered ``operator`` at ``skill``.

    ``n`` successful attempts (at most 3 x ``n``) into a new dataset at ``root``, seeded from
    :data:`PRIOR_SEED_OFFSET` + ``seed``; give ``root`` as ``JointLearningConfig.prior``.
    """
    from dexshare.operators.registry import build_operator
    from dexshare.sim import make

    task, first = make(task_name), PRIOR_SEED_OFFSET + seed
    op = build_operator(operator, task, skill=skill, seed=first)
    name = operator + (f":{skill}" if skill else "")
    return collect_demonstrations(task, op, n, root, seed=first, operator_name=name, progress=progress)


def prior_training_data(root: str | Path, task: Task) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(states, executed actions, episode_ends, human actions) of the successful episodes of a prior dataset.

    The dataset must be one of ``task``: its ``observation.state`` and ``action`` features have the task's
    sizes (:class:`~dexshare.errors.PriorDatasetError` otherwise, naming both), and at least one episode is
    successful (:class:`~dexshare.errors.NoValidEpisodesError`); a folder without a dataset raises
    :class:`~dexshare.errors.DatasetNotFoundError`. Nothing is written.
    """
    from dexshare.datasets.reader import DexshareDataset

    ds = DexshareDataset(root)
    for name, size in (("observation.state", task.obs_size), ("action", task.action_size)):
        shape = tuple(ds.features[name].shape) if name in ds.features else None
        if shape != (size,):
            what = "no feature" if shape is None else f"shape {shape}"
            raise PriorDatasetError(str(root), task.spec.name, f"{name} has {what}", f"{name} of shape ({size},)")
    s, a, ends, valid = valid_training_data(ds)
    human = ds.frames(valid, ["action.human"])["action.human"] if "action.human" in ds.features else a
    return s, a, ends, human
