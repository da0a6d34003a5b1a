"""The simulated user study of the method, and the downstream comparison of the data it produces.

**Study** (:func:`run_study`, ``dexshare study``): for each operator skill level, Algorithm 1
(:class:`~dexshare.learn.loop.JointLearning`) runs for ``rounds`` rounds; after every round's training the
operator is evaluated on the same held-out seeds at every γ of ``gammas`` (γ = 0 is the operator alone through
the identity blender, γ = 1 the agent alone). The final round gives the headline figures: assisted (the chosen
γ) vs unassisted (γ = 0) success, horizon ratio and collection-speed ratio, and full autonomy (γ = 1).

**Downstream** (:func:`run_downstream`, ``dexshare downstream``): two datasets of the same size in valid
(successful) episodes: ``40H``, 40 episodes of the operator alone; ``10H+30S``, the first 10 of those plus 30
collected with shared control by a diffusion assistant trained on the 10. Each agent kind (BC, BC-RNN,
diffusion) is trained on each dataset and evaluated *as a policy* (γ = 1, the operator ignored) on held-out
seeded episodes.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.learn.collect import (
    ASSIST_CONSENSUS,
    DEFAULT_ASSIST,
    EVAL_SEED_OFFSET,
    collect_episodes,
    collect_prior,
    valid_training_data,
)
from dexshare.learn.loop import (
    AGENT_IDLE_WINDOW,
    AGENT_OBS_HORIZON,
    ROUND_SEED_STRIDE,
    JointLearning,
    JointLearningConfig,
    JointLearningResult,
)
from dexshare.learn.metrics import RESET_TIME_S, CollectionStats, summarize
from dexshare.operators.registry import TASK_OPERATORS, build_operator
from dexshare.stats import paired_difference

__all__ = [
    "DOWNSTREAM_AGENTS",
    "GOALS",
    "HAND_TASKS",
    "DownstreamConfig",
    "DownstreamResult",
    "SkillResult",
    "StudyConfig",
    "StudyResult",
    "run_downstream",
    "run_study",
]

GOALS: Mapping[str, float] = {
    "success_gain": 0.30,
    "early_gain": 0.10,
    "no_harm": 0.05,
    "horizon_ratio": 0.7,
    "speed_ratio": 2.0,
    "round_drop": 0.05,
    "autonomy": 0.9,
    "downstream_gap": 0.05,
}
"""Thresholds the study's ``goals`` flags test, after the effects the method reports: assisted success >=
unassisted + 0.30 (``success_gain``); in the early regime (the agent of round 0) assisted >= the better of the
operator alone and the agent alone + 0.10 (``early_gain``); assisted >= unassisted − 0.05 (``no_harm``, the goal
for a good operator); horizon <= 0.7x, speed >= 2x; every round's collection success >= the previous one − 0.05
(``round_drop``); γ = 1 autonomy >= 0.9 after the loop; downstream 10H+30S within 0.05 of 40H."""

HAND_TASKS = ("hand_door", "hand_hammer", "hand_pick_place")
DOWNSTREAM_AGENTS = ("bc", "bc_rnn", "diffusion")


def _check_int(name: str, value: Any, lo: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise InvalidFieldError(name, value, f"an integer >= {lo}")


@dataclass(frozen=True)
class StudyConfig:
    """Settings of :func:`run_study` (defaults: the method's protocol).

    Attributes:
        task: the task's name.
        operator: the simulated operator (:data:`~dexshare.operators.registry.TASK_OPERATORS`).
        skills: the operator's skill levels.
        rounds: rounds of Algorithm 1, round 0 included (>= 3 for "success non-decreasing over 3 rounds").
        episodes: attempts per round.
        gamma: γ of the assisted rounds and of the "assisted" figure: a number in (0, 1] or an arbitration,
            ``"auto"``, ``"confidence"`` or ``"outcome"`` (default :data:`~dexshare.learn.collect.DEFAULT_ASSIST`).
        gammas: the γ sweep evaluated after every round (must include 0 and 1).
        eval_episodes: held-out attempts per γ.
        seed_set: the evaluation seeds, ``heldout`` (reported figures) or ``calibration`` (to choose a setting on).
        train_steps, finetune_steps: agent optimisation steps (0: the agent's defaults, 10000 / 2000).
        retrain: ``finetune`` or ``refit``, how every round after the first trains the agent
            (:data:`~dexshare.learn.loop.RETRAIN_MODES`).
        consensus: samples per blended step (``JointLearningConfig.consensus``).
        action_smoothing: moving-average window of the agent's training actions
            (``JointLearningConfig.action_smoothing``; 0: none).
        idle_window: the demonstrator's pauses dropped from the agent's training samples
            (``JointLearningConfig.idle_window``; default :data:`~dexshare.learn.loop.AGENT_IDLE_WINDOW`).
        prior: a dataset folder of earlier demonstrations of the task that joins every round's training data
            (``JointLearningConfig.prior``), or None.
        prior_episodes: instead of ``prior``, first collect this many successful attempts of the operator at
            ``prior_skill`` alone into ``out/prior`` (:func:`~dexshare.learn.collect.collect_prior`), every skill
            level's prior; 0 = none.
        prior_skill: the skill level of those prior demonstrations (default ``expert``).
        reset_time_s: operator time per attempt for the reset [s].
        seed: base seed.
        obs_horizon: states the agent is conditioned on (:data:`~dexshare.learn.loop.AGENT_OBS_HORIZON`).
        agent_hidden: width of the agent's denoiser MLP (0: the agent's default, 256).
        gamma_map: ``steps`` (k = round(γ K)) or ``share`` (k leaves the human 1 − γ; ``JointLearningConfig``).

    """

    task: str = "gripper_drawer"
    operator: str = "noisy_expert"
    skills: tuple[str, ...] = ("novice", "expert")
    rounds: int = 3
    episodes: int = 10
    gamma: float | str = DEFAULT_ASSIST
    gammas: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
    eval_episodes: int = 20
    seed_set: str = "heldout"
    train_steps: int = 0
    finetune_steps: int = 0
    retrain: str = "finetune"
    reset_time_s: float = RESET_TIME_S
    seed: int = 0
    obs_horizon: int = AGENT_OBS_HORIZON
    agent_hidden: int = 0
    gamma_map: str = "steps"
    consensus: int = ASSIST_CONSENSUS
    action_smoothing: int = 0
    idle_window: int = AGENT_IDLE_WINDOW
    prior: str | None = None
    prior_episodes: int = 0
    prior_skill: str = "expert"

    def __post_init__(self) -> None:
        if self.operator not in TASK_OPERATORS:
            raise UnknownChoiceError("operator", self.operator, TASK_OPERATORS)
        if not self.skills:
            raise InvalidFieldError("skills", self.skills, "at least one skill level")
        for name, lo in (("rounds", 1), ("episodes", 1), ("eval_episodes", 1), ("train_steps", 0)):
            _check_int(name, getattr(self, name), lo)
        _check_int("finetune_steps", self.finetune_steps, 0)
        _check_int("seed", self.seed, 0)
        _check_int("prior_episodes", self.prior_episodes, 0)
        if self.prior_episodes and self.prior is not None:
            raise InvalidFieldError("prior", self.prior, "None when prior_episodes > 0 (the study collects them)")
        if self.prior_episodes:
            self.loop_config(self.prior_skill)  # the prior's operator and skill are valid before any work
        gammas = tuple(float(g) for g in self.gammas)
        if 0.0 not in gammas or 1.0 not in gammas:
            raise InvalidFieldError("gammas", self.gammas, "a sweep that includes 0 (unassisted) and 1 (autonomy)")
        object.__setattr__(self, "gammas", gammas)
        object.__setattr__(self, "skills", tuple(self.skills))
        # the loop config validates gamma, reset_time_s and the skill names
        for skill in self.skills:
            self.loop_config(skill)

    def loop_config(self, skill: str) -> JointLearningConfig:
        """The :class:`JointLearningConfig` of one skill level (the assisted γ is evaluated too)."""
        evals = self.gammas if isinstance(self.gamma, str) or self.gamma in self.gammas else (*self.gammas, self.gamma)
        if self.operator == "noisy_expert":
            from dexshare.operators.registry import NOISY_EXPERT_SKILLS

            if skill not in NOISY_EXPERT_SKILLS:
                raise UnknownChoiceError("noisy_expert skill", skill, NOISY_EXPERT_SKILLS)
        return JointLearningConfig(
            task=self.task,
            operator=self.operator,
            skill=skill,
            rounds=self.rounds,
            episodes=self.episodes,
            gamma=self.gamma,
            reset_time_s=self.reset_time_s,
            train_steps=self.train_steps,
            finetune_steps=self.finetune_steps,
            retrain=self.retrain,
            eval_gammas=tuple(float(g) for g in evals),
            eval_episodes=self.eval_episodes,
            eval_seed_set=self.seed_set,
            seed=self.seed,
            obs_horizon=self.obs_horizon,
            agent_hidden=self.agent_hidden,
            gamma_map=self.gamma_map,
            consensus=self.consensus,
            action_smoothing=self.action_smoothing,
            idle_window=self.idle_window,
            prior=self.prior,
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        d = asdict(self)
        d["skills"], d["gammas"] = list(self.skills), list(self.gammas)
        return d


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


def _early(evals: Mapping[float | str, CollectionStats], key: float | str) -> dict[str, Any] | None:
    """The early-regime figures of one round's evaluation (see :class:`SkillResult`), None if incomplete."""
    if key not in evals or 0.0 not in evals or 1.0 not in evals:
        return None
    assisted, alone, agent = evals[key], evals[0.0], evals[1.0]
    better, ref = ("agent_alone", agent) if agent.success_rate > alone.success_rate else ("unassisted", alone)
    return {
        "assisted": assisted.success_rate,
        "unassisted": alone.success_rate,
        "agent_alone": agent.success_rate,
        "better_partner": better,
        "vs_better_partner": paired_difference(assisted.outcomes, ref.outcomes),
        "vs_unassisted": paired_difference(assisted.outcomes, alone.outcomes),
    }


@dataclass(frozen=True)
class SkillResult:
    """The study's figures for one skill level (from the final round's evaluation, same seeds throughout).

    Attributes:
        skill: the operator's skill level.
        assisted, unassisted: evaluation at the chosen γ and at γ = 0.
        autonomy: evaluation at γ = 1 (the agent alone).
        success_gain: assisted − unassisted success rate.
        horizon_ratio: assisted / unassisted mean horizon of the successes (None if either has none).
        speed_ratio: assisted / unassisted collection speed (None if unassisted is 0).
        success_per_round: collection success rate of every round (round 0 is γ = 0).
        success_vs_gamma: per round, ``{γ: success rate}`` of the evaluation sweep.
        paired: assisted − unassisted (``vs_unassisted``) and assisted − agent alone (``vs_agent_alone``), each
            ``{"diff", "ci95"}`` over the same seeds (:func:`~dexshare.stats.paired_difference`).
        early: the early regime, round 0's evaluation (the agent trained on round 0's episodes only):
            assisted, unassisted and agent-alone success, the better partner and assisted − that partner
            (paired); None when round 0 was not evaluated at the chosen γ, 0 and 1.
        run: the whole :class:`JointLearningResult`.

    """

    skill: str
    assisted: CollectionStats
    unassisted: CollectionStats
    autonomy: CollectionStats
    success_gain: float
    horizon_ratio: float | None
    speed_ratio: float | None
    success_per_round: tuple[float, ...]
    success_vs_gamma: tuple[Mapping[float | str, float], ...]
    paired: Mapping[str, Mapping[str, Any]]
    early: Mapping[str, Any] | None
    run: JointLearningResult

    @classmethod
    def from_run(cls, skill: str, gamma: float | str, run: JointLearningResult) -> SkillResult:
        """Figures of one finished run; ``gamma`` the assisted ratio."""
        last = run.rounds[-1].eval
        key: float | str = gamma if isinstance(gamma, str) else float(gamma)
        assisted = last.get(key)
        if assisted is None or 0.0 not in last or 1.0 not in last:
            raise InvalidFieldError(
                "gamma", key, f"γ evaluated in the final round (evaluated: {sorted(map(str, last))})"
            )
        un, auto = last[0.0], last[1.0]
        return cls(
            skill=skill,
            assisted=assisted,
            unassisted=un,
            autonomy=auto,
            success_gain=assisted.success_rate - un.success_rate,
            horizon_ratio=_ratio(assisted.horizon, un.horizon),
            speed_ratio=_ratio(assisted.collection_speed, un.collection_speed),
            success_per_round=tuple(r.collection.success_rate for r in run.rounds),
            success_vs_gamma=tuple({g: s.success_rate for g, s in r.eval.items()} for r in run.rounds),
            paired={
                "vs_unassisted": paired_difference(assisted.outcomes, un.outcomes),
                "vs_agent_alone": paired_difference(assisted.outcomes, auto.outcomes),
            },
            early=_early(run.rounds[0].eval, key),
            run=run,
        )

    def goals(self, task: str) -> dict[str, bool | None]:
        """Which :data:`GOALS` this skill level meets (None: not applicable / not measurable)."""
        rounds = self.success_per_round
        drop = GOALS["round_drop"]
        early = None if self.early is None else self.early["vs_better_partner"]["diff"] >= GOALS["early_gain"]
        return {
            "success_gain": self.success_gain >= GOALS["success_gain"],
            "early_gain": early,
            "no_harm": self.success_gain >= -GOALS["no_harm"],
            "horizon_ratio": None if self.horizon_ratio is None else self.horizon_ratio <= GOALS["horizon_ratio"],
            "speed_ratio": None if self.speed_ratio is None else self.speed_ratio >= GOALS["speed_ratio"],
            "success_non_decreasing": (
                None if len(rounds) < 3 else all(b >= a - drop for a, b in itertools.pairwise(rounds))
            ),
            "autonomy": self.autonomy.success_rate >= GOALS["autonomy"],
        }

    def to_dict(self, task: str) -> dict[str, Any]:
        """A JSON-ready dict (the run's rounds included)."""
        return {
            "skill": self.skill,
            "assisted": self.assisted.to_dict(),
            "unassisted": self.unassisted.to_dict(),
            "autonomy": self.autonomy.to_dict(),
            "success_gain": self.success_gain,
            "horizon_ratio": self.horizon_ratio,
            "speed_ratio": self.speed_ratio,
            "success_per_round": list(self.success_per_round),
            "success_vs_gamma": [{str(g): v for g, v in r.items()} for r in self.success_vs_gamma],
            "paired": {k: dict(v) for k, v in self.paired.items()},
            "early": None if self.early is None else dict(self.early),
            "goals": self.goals(task),
            "rounds": [r.to_dict() for r in self.run.rounds],
            "dataset": self.run.dataset,
            "checkpoint": self.run.checkpoint,
        }


@dataclass(frozen=True)
class StudyResult:
    """The study of one task: one :class:`SkillResult` per skill level."""

    config: StudyConfig
    skills: tuple[SkillResult, ...]
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "task": self.config.task,
            "operator": self.config.operator,
            "config": self.config.to_dict(),
            "skills": [s.to_dict(self.config.task) for s in self.skills],
            "wall_s": self.wall_s,
        }


def run_study(
    config: StudyConfig, out: str | Path, *, progress: bool = True, log: Callable[[str], None] | None = None
) -> StudyResult:
    """Run the study of ``config.task``; each skill level's run folder is ``out/<skill>``."""
    t0 = time.perf_counter()
    results = []
    prior = Path(out) / "prior" if config.prior_episodes else None
    if prior is not None:
        recs = collect_prior(
            config.task,
            config.operator,
            config.prior_skill,
            config.prior_episodes,
            prior,
            seed=config.seed,
            progress=progress,
        )
        if log is not None:
            log(f"prior: {sum(r.success for r in recs)} successful of {len(recs)} attempts at {config.prior_skill}")
    for skill in config.skills:
        loop = config.loop_config(skill)
        loop = loop if prior is None else replace(loop, prior=str(prior))
        run = JointLearning(loop, Path(out) / skill, progress=progress, log=log).run()
        results.append(SkillResult.from_run(skill, config.gamma, run))
    return StudyResult(config=config, skills=tuple(results), wall_s=time.perf_counter() - t0)


# ---------------------------------------------------------------------------------------------- downstream
@dataclass(frozen=True)
class DownstreamConfig:
    """Settings of :func:`run_downstream` (defaults: the method's protocol).

    Attributes:
        task, operator, skill: the task and the simulated operator.
        human_episodes: valid episodes of the human-only dataset (40).
        mixed_human: valid human-only episodes of the mixed dataset (10), the first of the human-only ones.
        mixed_shared: valid shared-control episodes of the mixed dataset (30).
        gamma: γ of the shared-control collection: a number in (0, 1], ``"auto"``, ``"confidence"`` or
            ``"outcome"`` (a schedule whose evidence of the operator alone is the 10H attempts; default
            :data:`~dexshare.learn.collect.DEFAULT_ASSIST`).
        agents: agent kinds trained as policies.
        eval_episodes: held-out attempts per trained policy.
        train_steps: optimisation steps of every fit (0: each agent's default, 10000).
        max_attempts_factor: at most this many attempts per valid episode asked for.
        horizon: the task's episode limit (0: the task's default).
        seed: base seed.
        obs_horizon: states the diffusion assistant and the diffusion policy are conditioned on
            (:data:`~dexshare.learn.loop.AGENT_OBS_HORIZON`; BC sees one state, BC-RNN its own ``seq_len``).

    """

    task: str = "gripper_drawer"
    operator: str = "noisy_expert"
    skill: str | None = "novice"
    human_episodes: int = 40
    mixed_human: int = 10
    mixed_shared: int = 30
    gamma: float | str = DEFAULT_ASSIST
    agents: tuple[str, ...] = DOWNSTREAM_AGENTS
    eval_episodes: int = 50
    train_steps: int = 0
    max_attempts_factor: int = 5
    horizon: int = 0
    seed: int = 0
    obs_horizon: int = AGENT_OBS_HORIZON

    def __post_init__(self) -> None:
        if self.operator not in TASK_OPERATORS:
            raise UnknownChoiceError("operator", self.operator, TASK_OPERATORS)
        for name in ("human_episodes", "mixed_human", "eval_episodes", "max_attempts_factor", "obs_horizon"):
            _check_int(name, getattr(self, name), 1)
        for name in ("mixed_shared", "train_steps", "horizon", "seed"):
            _check_int(name, getattr(self, name), 0)
        if self.mixed_human > self.human_episodes:
            raise InvalidFieldError("mixed_human", self.mixed_human, f"<= human_episodes ({self.human_episodes})")
        for kind in self.agents:
            if kind not in DOWNSTREAM_AGENTS:
                raise UnknownChoiceError("agent", kind, DOWNSTREAM_AGENTS)
        object.__setattr__(self, "agents", tuple(self.agents))
        JointLearningConfig(task=self.task, operator=self.operator, skill=self.skill, gamma=self.gamma)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        d = asdict(self)
        d["agents"] = list(self.agents)
        return d


@dataclass(frozen=True)
class DownstreamResult:
    """Policies trained on ``40H`` vs ``10H+30S``.

    Attributes:
        config: the settings.
        datasets: per dataset name, ``{"valid": n, "attempts": n, "frames": n, "path": ...}``.
        policies: ``{agent kind: {dataset name: stats of the policy alone on the held-out seeds}}``.
        gap: ``{agent kind: success(10H+30S) − success(40H)}``.
        paired: ``{agent kind: {"diff", "ci95"}}``, that gap paired over the same held-out seeds.
        notes: what did not go to plan (e.g. fewer valid episodes than asked within the attempt budget).

    """

    config: DownstreamConfig
    datasets: Mapping[str, Mapping[str, Any]]
    policies: Mapping[str, Mapping[str, CollectionStats]]
    gap: Mapping[str, float]
    wall_s: float
    notes: tuple[str, ...] = field(default_factory=tuple)
    paired: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "task": self.config.task,
            "config": self.config.to_dict(),
            "datasets": {k: dict(v) for k, v in self.datasets.items()},
            "policies": {k: {d: s.to_dict() for d, s in v.items()} for k, v in self.policies.items()},
            "gap": dict(self.gap),
            "paired": {k: dict(v) for k, v in self.paired.items()},
            "goal_within": GOALS["downstream_gap"],
            "goals": {k: g >= -GOALS["downstream_gap"] for k, g in self.gap.items()},
            "notes": list(self.notes),
            "wall_s": self.wall_s,
        }


def _make_agent(
    kind: str, seed: int, obs_horizon: int = AGENT_OBS_HORIZON, idle_window: int = AGENT_IDLE_WINDOW
) -> Any:
    from dexshare.agents import BCAgent, BCConfig, BCRNNAgent, BCRNNConfig, DiffusionAgent, DiffusionConfig

    if kind == "bc":
        return BCAgent(BCConfig(seed=seed, idle_window=idle_window))
    if kind == "bc_rnn":
        return BCRNNAgent(BCRNNConfig(seed=seed, idle_window=idle_window))
    return DiffusionAgent(DiffusionConfig(seed=seed, obs_horizon=obs_horizon, idle_window=idle_window))


def run_downstream(
    config: DownstreamConfig, out: str | Path, *, progress: bool = True, log: Callable[[str], None] | None = None
) -> DownstreamResult:
    """Collect the two datasets into ``out/40H`` and ``out/10H+30S``, train every agent kind on each, evaluate."""
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.blend import FixedRatio, IdentityBlender, LinearBlender, OutcomeSchedule
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.datasets.writer import DatasetWriter
    from dexshare.learn.collect import make_assist, task_writer
    from dexshare.operators.expert import ExpertOperator
    from dexshare.sim import make
    from dexshare.sim.bounds import action_box

    say = log or (lambda line: None)
    t0 = time.perf_counter()
    cfg = config
    task = make(cfg.task, horizon=cfg.horizon)
    op = build_operator(cfg.operator, task, skill=cfg.skill, seed=cfg.seed)
    op_name = cfg.operator + (f":{cfg.skill}" if cfg.skill else "")
    out = Path(out)
    notes: list[str] = []
    human = IdentityBlender(task.action_size)

    def writer(name: str) -> DatasetWriter:
        return task_writer(task, out / name)

    def collect(w: DatasetWriter, blender: Any, ratio: Any, want: int, seed: int, rnd: int, label: str) -> int:
        recs = collect_episodes(
            task,
            op,
            blender,
            ratio,
            want * cfg.max_attempts_factor,
            writer=w,
            round_index=rnd,
            seed=seed,
            operator_name=op_name,
            until_successes=want,
            progress=progress,
            desc=label,
        )
        wins = sum(r.success for r in recs)
        if wins < want:
            notes.append(f"{label}: {wins} valid of {want} asked within {len(recs)} attempts")
        say(f"{label}: {wins} valid in {len(recs)} attempts")
        return len(recs)

    # 40H: the operator alone until `human_episodes` valid episodes.
    with writer("40H") as w:
        attempts_h = collect(w, human, FixedRatio(0.0), cfg.human_episodes, cfg.seed, 0, "40H human")
    ds_h = DexshareDataset(out / "40H")
    valid_h = ds_h.select(success=True)
    # 10H+30S: the same first `mixed_human` valid human episodes (same seeds: identical), an assistant trained
    # on them, then `mixed_shared` valid shared-control episodes on fresh seeds.
    with writer("10H+30S") as w:
        attempts_m = collect(w, human, FixedRatio(0.0), cfg.mixed_human, cfg.seed, 0, "10H human")
    ds_m = DexshareDataset(out / "10H+30S")
    seeds_h = [ds_h.episodes[i].extra.get("seed") for i in valid_h[: cfg.mixed_human]]
    seeds_m = [ds_m.episodes[i].extra.get("seed") for i in ds_m.select(success=True)]
    if seeds_m != seeds_h:
        notes.append("10H: the human episodes differ from the first ones of 40H (a non-deterministic operator)")
    s, a, ends, _ = valid_training_data(ds_m)
    box = action_box(task)
    assistant = DiffusionAgent(
        DiffusionConfig(seed=cfg.seed, obs_horizon=cfg.obs_horizon, idle_window=AGENT_IDLE_WINDOW)
    )
    assistant.fit(s, a, ends, steps=cfg.train_steps or None, action_bounds=box)
    schedule = OutcomeSchedule() if cfg.gamma == "outcome" else None
    for e in ds_m.episodes if schedule else ():  # 10H: the schedule's evidence of the operator alone, as in a loop
        schedule.observe(0.0, bool(e.success))  # type: ignore[union-attr]
    with writer("10H+30S") as w:
        attempts_m += collect(
            w,
            *make_assist(cfg.gamma, assistant, schedule=schedule),
            cfg.mixed_shared,
            cfg.seed + ROUND_SEED_STRIDE,
            1,
            "30S shared",
        )
    ds_m = DexshareDataset(out / "10H+30S")
    datasets = {
        "40H": {"valid": len(valid_h), "attempts": attempts_h, "frames": ds_h.num_frames, "path": str(out / "40H")},
        "10H+30S": {
            "valid": len(ds_m.select(success=True)),
            "attempts": attempts_m,
            "frames": ds_m.num_frames,
            "path": str(out / "10H+30S"),
        },
    }
    dummy = ExpertOperator(task)  # stepped but ignored at γ = 1: the policy acts alone
    policies: dict[str, dict[str, CollectionStats]] = {}
    for kind in cfg.agents:
        policies[kind] = {}
        for name, ds in (("40H", ds_h), ("10H+30S", ds_m)):
            s, a, ends, _ = valid_training_data(ds)
            agent = _make_agent(kind, cfg.seed, cfg.obs_horizon)
            res = agent.fit(s, a, ends, steps=cfg.train_steps or None, action_bounds=box)
            recs = collect_episodes(
                task,
                dummy,
                LinearBlender(agent),
                FixedRatio(1.0),
                cfg.eval_episodes,
                seeds=[EVAL_SEED_OFFSET + i for i in range(cfg.eval_episodes)],
                progress=progress,
                desc=f"eval {kind} on {name}",
            )
            stats = summarize(recs, task.spec.control_hz)
            policies[kind][name] = stats
            say(f"{kind} on {name}: loss {res.loss_last:.3f}, policy success {stats.success_rate:.2f}")
    gap = {k: v["10H+30S"].success_rate - v["40H"].success_rate for k, v in policies.items()}
    paired = {k: paired_difference(v["10H+30S"].outcomes, v["40H"].outcomes) for k, v in policies.items()}
    return DownstreamResult(cfg, datasets, policies, gap, time.perf_counter() - t0, tuple(notes), paired)
