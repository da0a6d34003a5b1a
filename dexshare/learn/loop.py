"""The joint-learning loop (the method's Algorithm 1).

**Algorithm 1** (:class:`JointLearning`): round 0 collects N episodes at γ = 0 (the human alone) and trains the
agent (a :class:`~dexshare.agents.DiffusionAgent`) on the valid (successful) episodes; every next round collects
N episodes with the agent sharing control through the diffusion blender (fixed γ, or adaptive γ), and the
agent is fine-tuned on *all* valid episodes so far. Optionally, after every round's training the operator is
evaluated on held-out seeds at a sweep of γ (``eval_gammas``; γ = 0 is the unassisted baseline on the same
seeds, γ = 1 the agent alone). Collection itself is :func:`~dexshare.learn.collect.collect_episodes`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.agents._arrays import is_idle_window, is_smoothing_window
from dexshare.errors import InvalidFieldError, NoValidEpisodesError, PriorDatasetError, UnknownChoiceError
from dexshare.learn.collect import (
    ARBITRATIONS,
    ASSIST_CONSENSUS,
    DEFAULT_ASSIST,
    SEED_SETS,
    collect_episodes,
    evaluate,
    make_assist,
    prior_training_data,
    seed_offset,
    task_writer,
    valid_training_data,
)
from dexshare.learn.metrics import RESET_TIME_S, CollectionStats, summarize
from dexshare.operators.registry import TASK_OPERATORS, build_operator

if TYPE_CHECKING:
    from dexshare.agents import DiffusionAgent
    from dexshare.blend import Blender, ControlRatio, OutcomeSchedule
    from dexshare.datasets.writer import DatasetWriter

__all__ = [
    "AGENT_IDLE_WINDOW",
    "AGENT_OBS_HORIZON",
    "GAMMA_MAPS",
    "RETRAIN_MODES",
    "ROUND_SEED_STRIDE",
    "SHARE_TABLE_STATES",
    "JointLearning",
    "JointLearningConfig",
    "JointLearningResult",
    "RoundResult",
    "run_joint_learning",
]

AGENT_OBS_HORIZON = 2
"""States the loop's diffusion agent is conditioned on by default (``DiffusionConfig.obs_horizon``), Diffusion
Policy's default; ``dexshare bench autonomy`` compares history lengths."""

AGENT_IDLE_WINDOW = 10
"""The loop's agents drop the demonstrator's pauses from their training samples by default
(``TrainConfig.idle_window``: a frame that starts 10 frames in which the commanded wrist moves under 2 cm, turns
under 0.1 rad and the fingers stay put; the first 2 frames of each pause are kept). Teleoperated demonstrations
hold still while the operator waits (for a grasp to close, to look), and a policy cloned from frames that are
mostly holds learns to hold; ``dexshare bench autonomy --idle-window 0,10`` measures it per demonstration
source."""

GAMMA_MAPS = ("steps", "share")
"""How γ sets the diffusion blend's k (``JointLearningConfig.gamma_map``)."""

RETRAIN_MODES = ("finetune", "refit")
"""How every round after the first trains the agent: ``finetune`` continues the current weights (normalisers
kept from the first fit) for ``finetune_steps``; ``refit`` fits a fresh agent (new normalisers, ``train_steps``)
on all valid data so far."""

SHARE_TABLE_STATES = 20
"""Evenly spaced valid frames the ``share`` mapping measures the human's share on, after every training."""

ROUND_SEED_STRIDE = 10_000
"""Collection episode ``i`` of round ``r`` uses task seed ``seed + r * ROUND_SEED_STRIDE + i``."""


# ---------------------------------------------------------------------------------------------- Algorithm 1
@dataclass(frozen=True)
class JointLearningConfig:
    """Settings of :class:`JointLearning` (the method's Algorithm 1).

    Attributes:
        task: the simulated task's name.
        operator: a name in :data:`~dexshare.operators.registry.TASK_OPERATORS`.
        skill: the operator's skill level (None: the operator's default).
        rounds: rounds in all, round 0 (γ = 0) included (>= 1).
        episodes: attempts per round (N).
        gamma: γ of the assisted rounds: a number in (0, 1], ``"auto"`` (:class:`AdaptiveRatio`),
            ``"confidence"`` (:class:`~dexshare.blend.ConfidenceBlender`, the share chosen each step), or
            ``"outcome"`` (:class:`~dexshare.blend.OutcomeSchedule`: γ per attempt from the loop's own labelled
            attempts, round 0's included; its evaluation uses the share it chose, and it is saved as
            ``out/arbitration.json`` beside the agent).
        reset_time_s: operator time per attempt for the reset [s].
        train_steps: optimisation steps of the first fit (0: the agent config's default, 10000).
        finetune_steps: optimisation steps of every fine-tune (0: the agent config's default, 2000).
        retrain: how every round after the first trains the agent on all valid data so far, one of
            :data:`RETRAIN_MODES`: ``finetune`` (the method's: the current weights go on for ``finetune_steps``,
            the normalisers stay those of the first fit) or ``refit`` (a fresh agent is fitted for
            ``train_steps``, its normalisers and action box set from all that data).
        eval_gammas: γ values at which the operator is evaluated after every round's training (may be empty).
        eval_episodes: attempts per evaluated γ (held-out seeds, the same for every γ and round).
        eval_every_round: evaluate after every round (True) or after the final round only (False).
        eval_seed_set: the evaluation seeds, ``heldout`` (reported figures) or ``calibration`` (to choose a
            setting on; :data:`~dexshare.learn.collect.SEED_SETS`).
        seed: base seed of tasks, operators and the agent.
        horizon: the task's episode limit (0: the task's default).
        agent_seed: seed of the agent's weights and batches.
        obs_horizon: states the agent is conditioned on (the current one and the T - 1 before it;
            :data:`AGENT_OBS_HORIZON` by default, see there).
        agent_hidden: width of the agent's denoiser MLP (0: the agent config's default, 256).
        action_smoothing: the agent's ``action_smoothing`` (:class:`~dexshare.agents.TrainConfig`): window of the
            centred moving average its training actions are smoothed with at every fit and fine-tune (0: none);
            the dataset keeps the actions as executed.
        idle_window: the agent's ``idle_window`` (:class:`~dexshare.agents.TrainConfig`): the demonstrator's
            pauses of this many frames are dropped from its training samples (0: keep every frame;
            :data:`AGENT_IDLE_WINDOW` by default); the dataset keeps every frame.
        consensus: samples per blended step of every γ > 0, in the rounds and the evaluations (the blenders'
            ``consensus``: the medoid of that many blends is executed; default
            :data:`~dexshare.learn.collect.ASSIST_CONSENSUS`).
        prior: a dataset folder of earlier demonstrations of the task (e.g. an experienced operator's), or None:
            its successful episodes join every round's training data, before the loop's own valid ones (round 0's
            agent is fitted on both; with no valid episode of its own yet the loop trains on the prior alone).
            It is only read; the loop's dataset holds the loop's episodes alone. Checked when the loop is built
            (:func:`~dexshare.learn.collect.prior_training_data`).
        gamma_map: how γ sets the diffusion blend's k: ``steps`` (the method's k = round(γ K)) or ``share``
            (after every training, the human's share at every k is measured on the valid episodes,
            :func:`~dexshare.blend.influence.share_table`, and k is the step that leaves the human 1 − γ).

    """

    task: str = "gripper_drawer"
    operator: str = "noisy_expert"
    skill: str | None = None
    rounds: int = 3
    episodes: int = 10
    gamma: float | str = DEFAULT_ASSIST
    reset_time_s: float = RESET_TIME_S
    train_steps: int = 0
    finetune_steps: int = 0
    retrain: str = "finetune"
    eval_gammas: tuple[float, ...] = ()
    eval_episodes: int = 0
    eval_every_round: bool = True
    eval_seed_set: str = "heldout"
    seed: int = 0
    horizon: int = 0
    agent_seed: int = 0
    obs_horizon: int = AGENT_OBS_HORIZON
    agent_hidden: int = 0
    gamma_map: str = "steps"
    consensus: int = ASSIST_CONSENSUS
    action_smoothing: int = 0
    idle_window: int = AGENT_IDLE_WINDOW
    prior: str | None = None

    def __post_init__(self) -> None:
        if self.prior is not None and (not isinstance(self.prior, str) or not self.prior):
            raise InvalidFieldError("prior", self.prior, "a dataset folder (a non-empty path) or None")
        if self.operator not in TASK_OPERATORS:
            raise UnknownChoiceError("operator", self.operator, TASK_OPERATORS)
        if not is_smoothing_window(self.action_smoothing):
            raise InvalidFieldError("action_smoothing", self.action_smoothing, "0 (none) or an odd window >= 1")
        if not is_idle_window(self.idle_window):
            raise InvalidFieldError("idle_window", self.idle_window, "0 (keep every frame) or an integer >= 2 [frames]")
        if self.gamma_map not in GAMMA_MAPS:
            raise UnknownChoiceError("gamma_map", self.gamma_map, GAMMA_MAPS)
        if self.retrain not in RETRAIN_MODES:
            raise UnknownChoiceError("retrain", self.retrain, RETRAIN_MODES)
        if self.eval_seed_set not in SEED_SETS:
            raise UnknownChoiceError("eval seed set", self.eval_seed_set, SEED_SETS)
        for name, lo in (
            ("rounds", 1),
            ("episodes", 1),
            ("train_steps", 0),
            ("finetune_steps", 0),
            ("obs_horizon", 1),
            ("consensus", 1),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InvalidFieldError(name, v, f"an integer >= {lo}")
        for name in ("eval_episodes", "horizon", "seed", "agent_seed", "agent_hidden"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidFieldError(name, v, "an integer >= 0")
        if isinstance(self.gamma, str):
            if self.gamma not in ARBITRATIONS:
                raise UnknownChoiceError("gamma", self.gamma, ("a number in (0, 1]", *ARBITRATIONS))
        elif isinstance(self.gamma, bool) or not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma <= 1.0):
            raise InvalidFieldError("gamma", self.gamma, "a number in (0, 1], " + ", ".join(map(repr, ARBITRATIONS)))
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
        arbitration: the learned arbitration's state after the round (``gamma="outcome"``: the schedule's arms,
            their attempts and successes, and its choice), or None.

    """

    round: int
    gamma: float | str
    assisted: bool
    collection: CollectionStats
    valid_episodes: int
    train: Mapping[str, Any] | None
    eval: Mapping[float | str, CollectionStats] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    arbitration: Mapping[str, Any] | None = None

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
            "arbitration": None if self.arbitration is None else dict(self.arbitration),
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


def _join(
    prior: tuple[np.ndarray, ...], own: tuple[np.ndarray, ...] | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The prior's training arrays followed by the loop's own (states, actions, episode ends, human actions)."""
    ps, pa, pends, ph = prior
    if own is None:
        return ps, pa, pends, ph
    s, a, ends, h = own
    return (
        np.concatenate([ps, s]),
        np.concatenate([pa, a]),
        np.concatenate([pends, ends + len(ps)]),
        np.concatenate([ph, h]),
    )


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
        self._prior: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.schedule: OutcomeSchedule | None = None
        if config.gamma == "outcome":
            from dexshare.blend import OutcomeSchedule

            self.schedule = OutcomeSchedule()
        if config.prior is not None:
            if Path(config.prior).resolve() == self.dataset_dir.resolve():
                raise PriorDatasetError(config.prior, config.task, "it is the loop's own dataset", "another folder")
            self._prior = prior_training_data(config.prior, self.task)

    @property
    def dataset_dir(self) -> Path:
        """``out/dataset``."""
        return self.out / "dataset"

    @property
    def checkpoint_dir(self) -> Path:
        """``out/agent``."""
        return self.out / "agent"

    @property
    def schedule_path(self) -> Path:
        """``out/arbitration.json``: the outcome schedule (``gamma="outcome"``), saved after every training."""
        from dexshare.blend.schedule import SCHEDULE_FILE

        return self.out / SCHEDULE_FILE

    def _writer(self) -> DatasetWriter:
        return task_writer(self.task, self.dataset_dir)

    def _train(self, rnd: int) -> tuple[dict[str, Any] | None, int, list[str]]:
        from dexshare.agents import DiffusionAgent, DiffusionConfig
        from dexshare.datasets.reader import DexshareDataset
        from dexshare.sim.bounds import action_box

        cfg = self.config
        ds = DexshareDataset(self.dataset_dir)
        own = None
        valid: list[int] = []
        try:
            s, a, ends, valid = valid_training_data(ds)
            human = ds.frames(valid, ["action.human"])["action.human"] if cfg.gamma_map == "share" else a
            own = (s, a, ends, human)
        except NoValidEpisodesError:
            if self._prior is None:
                return None, 0, [f"round {rnd}: no valid (successful) episode yet, the agent is not trained"]
        if self._prior is not None:
            s, a, ends, human = _join(self._prior, own)
        if len(s) < 2:
            return None, len(valid), [f"round {rnd}: {len(s)} frame(s) of valid data, the agent is not trained"]
        if self.agent is None or cfg.retrain == "refit":
            agent_cfg = DiffusionConfig(
                seed=cfg.agent_seed,
                obs_horizon=cfg.obs_horizon,
                hidden=cfg.agent_hidden or DiffusionConfig.hidden,
                action_smoothing=cfg.action_smoothing,
                idle_window=cfg.idle_window,
            )
            agent = DiffusionAgent(agent_cfg)
            res = agent.fit(s, a, ends, steps=cfg.train_steps or None, action_bounds=action_box(self.task))
            self.agent = agent
            summary = _train_summary(res, "fit")
        else:
            res = self.agent.finetune(s, a, ends, steps=cfg.finetune_steps or None)
            summary = _train_summary(res, "finetune") | {k: float(v) for k, v in res.info.items()}
        self.agent.save(self.checkpoint_dir)
        prior = 0 if self._prior is None else len(self._prior[2])
        if prior:
            summary["prior_episodes"] = prior
        if cfg.gamma_map == "share":
            from dexshare.blend import DiffusionBlender
            from dexshare.blend.influence import share_table

            idx = np.linspace(0, len(s) - 1, min(SHARE_TABLE_STATES, len(s))).round().astype(int)
            self._share = share_table(DiffusionBlender(self.agent), s[idx], human[idx])
            summary["share_table"] = [round(float(x), 4) for x in self._share]
        self.log(
            f"round {rnd}: {summary['kind']} on {len(valid)} valid episodes"
            + (f" and {prior} prior ones" if prior else "")
            + f" ({len(s)} frames), "
            f"{summary['steps']} steps, loss {summary['loss_first']:.3f} -> {summary['loss_last']:.3f}"
        )
        return summary, len(valid), []

    def _blender(self, gamma: float | str) -> tuple[Blender, ControlRatio]:
        from dexshare.blend import FixedRatio, IdentityBlender

        if self.agent is None:
            return IdentityBlender(self.task.action_size), FixedRatio(0.0)
        return make_assist(
            gamma, self.agent, share_table=self._share, consensus=self.config.consensus, schedule=self.schedule
        )

    def evaluate(self, gamma: float | str, n: int, *, desc: str = "eval") -> CollectionStats:
        """The operator on ``n`` evaluation seeds (``eval_seed_set``) at γ (a number or an arbitration name).

        γ = 0 is the operator alone through :class:`~dexshare.blend.IdentityBlender` (so a_s = a_h exactly);
        ``"outcome"`` is the fixed share the schedule has chosen so far (the operator alone when it chose 0);
        raises :class:`~dexshare.errors.NoValidEpisodesError` for γ > 0 before any agent was trained.
        """
        from dexshare.blend import IdentityBlender

        g: float | str = gamma
        if gamma == "outcome":
            assert self.schedule is not None
            g = self.schedule.chosen
        if g == 0.0:
            blender: Blender = IdentityBlender(self.task.action_size)
        elif self.agent is None:
            raise NoValidEpisodesError(str(self.dataset_dir), 0)
        else:
            blender = self._blender(g)[0]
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
            seed_offset=seed_offset(self.config.eval_seed_set),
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
                if self.schedule is not None and assisted:
                    self.schedule.new_agent()  # this round's agent was trained after the evidence so far
                records = collect_episodes(
                    self.task,
                    self.operator,
                    blender,
                    ratio,
                    cfg.episodes,
                    writer=writer,
                    round_index=rnd,
                    seed=cfg.seed + rnd * ROUND_SEED_STRIDE,
                    reset_time_s=cfg.reset_time_s,
                    operator_name=self.operator_name,
                    progress=self.progress,
                    desc=f"round {rnd} collect (gamma={gamma})",
                )
                stats = summarize(records, hz, cfg.reset_time_s)
                if self.schedule is not None and not assisted:
                    for r in records:  # the operator alone: evidence for the schedule's γ = 0
                        self.schedule.observe(0.0, r.success)
                self.log(
                    f"round {rnd}: gamma={gamma} success {stats.successes}/{stats.episodes}, "
                    f"horizon {stats.horizon}, speed {stats.collection_speed:.1f} ep/h"
                )
                train, n_valid, train_notes = self._train(rnd)
                notes += train_notes
                if self.schedule is not None and self.agent is not None:
                    self.schedule.save(self.schedule_path, task=cfg.task, agent_digest=self.agent.weights_digest())
                evals: dict[float | str, CollectionStats] = {}
                evaluated = cfg.eval_every_round or rnd == cfg.rounds - 1
                sweep: list[float | str] = [*cfg.eval_gammas, *([cfg.gamma] if isinstance(cfg.gamma, str) else [])]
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
                        arbitration=None if self.schedule is None else self.schedule.to_dict(),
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
