"""Assistance arms side by side: one operator, one agent, the same held-out seeds for every arm (paired).

:func:`run_assist` fits a default :class:`~dexshare.agents.DiffusionAgent` (the loop's state history, the task's
action box) on episodes of the task's scripted expert, then runs the operator on ``episodes`` held-out seeds
(``EVAL_SEED_OFFSET + i``, the same for every arm; ``seed_set="calibration"``: the disjoint calibration seeds
``CALIBRATION_SEED_OFFSET + i``, to choose a setting on) through :func:`~dexshare.learn.collect.collect_episodes`
once per arm. Each arm is written as text (:mod:`dexshare.experiments.arms`).

The agent is fitted on expert episodes (:data:`DEMO_SOURCES`), or given.

Every arm reports its success with a Wilson 95 % interval and its paired difference from the operator alone
(``0``) and from the agent alone (``1``) where those arms are run, with a 95 % normal interval of the mean of
the per-seed differences.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.experiments.arms import arm_blender, parse_arms
from dexshare.learn.collect import SEED_SETS

if TYPE_CHECKING:
    from dexshare.agents import DiffusionAgent
    from dexshare.operators.base import Operator
    from dexshare.sim.base import Task

__all__ = [
    "ASSIST_OPERATORS",
    "DEMO_SOURCES",
    "SEED_SETS",
    "AssistConfig",
    "arm_blender",
    "fit_expert_agent",
    "parse_arms",
    "run_assist",
]


ASSIST_OPERATORS = ("expert", "noisy_expert", "simulated_human", "noisy_pilot")
"""Operators of :func:`run_assist`: the task operators, and ``noisy_pilot`` (the scripted expert behind a
:class:`~dexshare.operators.base.NoisyPilot` of ``epsilon``, random actions uniform in the task's action box)."""


@dataclass(frozen=True)
class AssistConfig:
    """Settings of :func:`run_assist`.

    Attributes:
        task: the simulated task.
        operator: one of :data:`ASSIST_OPERATORS`.
        skill: the operator's skill level (``simulated_human``, ``noisy_expert``; None: its default).
        epsilon: ε of the ``noisy_pilot`` operator.
        arms: the arms (see the module docstring), as :func:`parse_arms` gives them.
        episodes: held-out seeds per arm (the same seeds in every arm).
        demos: expert episodes the agent is fitted on (seeds 0 .. demos - 1; the successful ones).
        demo_source: one of :data:`DEMO_SOURCES`.
        train_steps: the agent's optimisation steps (0: its default).
        seed: the agent's seed and the operator's.
        seed_set: ``heldout`` (task seeds ``EVAL_SEED_OFFSET + i``, where every reported figure comes from) or
            ``calibration`` (``CALIBRATION_SEED_OFFSET + i``, disjoint from them: to choose a setting on).
        reaction_time_s: overrides the ``simulated_human``'s reaction time [s] (None: its skill level's), to
            measure how the operator's visuomotor delay interacts with assistance.

    """

    task: str = "gripper_pick_place"
    operator: str = "simulated_human"
    skill: str | None = "typical"
    epsilon: float = 0.6
    arms: tuple[str, ...] = ("0", "0.1", "0.25", "0.5", "auto", "confidence", "1")
    episodes: int = 30
    demos: int = 20
    demo_source: str = "auto"
    train_steps: int = 0
    seed: int = 0
    seed_set: str = "heldout"
    reaction_time_s: float | None = None

    def __post_init__(self) -> None:
        if self.seed_set not in SEED_SETS:
            raise UnknownChoiceError("seed set", self.seed_set, SEED_SETS)
        if self.operator not in ASSIST_OPERATORS:
            raise UnknownChoiceError("operator", self.operator, ASSIST_OPERATORS)
        if self.demo_source not in DEMO_SOURCES:
            raise UnknownChoiceError("demo source", self.demo_source, DEMO_SOURCES)
        if self.demo_source == "auto":
            source = "simulated_human" if self.operator == "simulated_human" else "scripted"
            object.__setattr__(self, "demo_source", source)
        object.__setattr__(self, "arms", parse_arms(self.arms))
        for name, lo in (("episodes", 1), ("demos", 1), ("train_steps", 0), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InvalidFieldError(name, v, f"an integer >= {lo}")
        r = self.reaction_time_s
        if r is not None:
            if self.operator != "simulated_human":
                raise InvalidFieldError("reaction_time_s", r, "None for any operator but simulated_human")
            from dexshare.operators.skill import SkillLevel

            SkillLevel(reaction_time_s=r)  # the skill level's own check of a delay
        e = self.epsilon
        if isinstance(e, bool) or not isinstance(e, (int, float)) or not 0.0 <= e <= 1.0:
            raise InvalidFieldError("epsilon", e, "a probability in [0, 1]")


def make_operator(cfg: AssistConfig, task: Task) -> tuple[Operator, str]:
    """The operator of ``cfg`` for ``task`` and its label."""
    from dexshare.operators.registry import build_operator

    if cfg.operator == "noisy_pilot":
        from dexshare.operators.base import NoisyPilot
        from dexshare.operators.expert import ExpertOperator
        from dexshare.sim.bounds import action_bounds

        low, high = action_bounds(task)
        return NoisyPilot(ExpertOperator(task), cfg.epsilon, low, high, seed=cfg.seed), f"noisy_pilot:{cfg.epsilon:g}"
    skill = None if cfg.operator == "expert" else cfg.skill
    label = cfg.operator + ("" if skill is None else f":{skill}")
    if cfg.reaction_time_s is not None:
        from dataclasses import replace

        from dexshare.operators.human import resolve_skill
        from dexshare.operators.skill import EXPERT

        # skill None: the SimulatedHuman's own default level, EXPERT
        base = resolve_skill(EXPERT if skill is None else skill, task.name)
        level = replace(base, reaction_time_s=float(cfg.reaction_time_s))
        return (
            build_operator(cfg.operator, task, skill=level, seed=cfg.seed),
            f"{label}:reaction_{cfg.reaction_time_s:g}s",
        )
    return build_operator(cfg.operator, task, skill=skill, seed=cfg.seed), label


DEMO_SOURCES = ("auto", "scripted", "simulated_human")
"""Where the agent's demonstrations come from: the task's scripted expert, or the ``SimulatedHuman`` at skill
``expert`` (its successful episodes, recorded as any collection is); ``auto``: the ``SimulatedHuman`` for a
``simulated_human`` operator (its actions pass through the hand retargeting), the scripted expert otherwise."""


def expert_training_data(task: Task, demos: int, source: str, seed: int = 0) -> tuple[Any, Any, Any, int]:
    """(states, actions, episode ends, successes) of ``demos`` expert episodes from ``source`` (not ``auto``)."""
    if source not in DEMO_SOURCES[1:]:
        raise UnknownChoiceError("demo source", source, DEMO_SOURCES[1:])
    if source == "scripted":
        from dexshare.learn.quick_agent import expert_demos

        return expert_demos(task, demos, seed)
    import tempfile
    from pathlib import Path

    from dexshare.blend import FixedRatio, IdentityBlender
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.learn.collect import collect_episodes, task_writer, valid_training_data
    from dexshare.operators.registry import build_operator

    op = build_operator("simulated_human", task, skill="expert", seed=seed)
    with tempfile.TemporaryDirectory(prefix="dexshare-assist-") as tmp:
        root = Path(tmp) / "demos"
        with task_writer(task, root) as w:
            recs = collect_episodes(
                task, op, IdentityBlender(task.action_size), FixedRatio(0.0), demos, writer=w, seed=seed, progress=False
            )
        s, a, ends, _ = valid_training_data(DexshareDataset(root))
    return s, a, ends, sum(r.success for r in recs)


def fit_expert_agent(
    task: Task, demos: int, *, source: str = "scripted", train_steps: int = 0, seed: int = 0
) -> tuple[DiffusionAgent, dict[str, Any]]:
    """A default diffusion agent (the loop's state history, the task's action box) on expert episodes."""
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.learn.loop import AGENT_IDLE_WINDOW, AGENT_OBS_HORIZON
    from dexshare.sim.bounds import action_box

    s, a, ends, wins = expert_training_data(task, demos, source, seed)
    agent = DiffusionAgent(DiffusionConfig(obs_horizon=AGENT_OBS_HORIZON, idle_window=AGENT_IDLE_WINDOW, seed=seed))
    t0 = time.perf_counter()
    res = agent.fit(s, a, ends, steps=train_steps or None, action_bounds=action_box(task))
    facts = {
        "demo_source": source,
        "demos": demos,
        "demo_successes": wins,
        "frames": int(s.shape[0]),
        "train_steps": res.steps,
        "fit_s": round(time.perf_counter() - t0, 1),
        "loss_last": round(float(res.loss_last), 4),
    }
    return agent, facts


def measured_share_table(task: Task, agent: DiffusionAgent) -> np.ndarray:
    """(K + 1,) the human's share at every k, measured as the loop's ``share`` map does (see the module docstring)."""
    from dexshare.blend import DiffusionBlender
    from dexshare.blend.influence import share_table
    from dexshare.learn.loop import SHARE_TABLE_STATES
    from dexshare.learn.quick_agent import expert_demos

    s, a, _, _ = expert_demos(task, 5, seed=500)
    idx = np.linspace(0, len(s) - 1, min(SHARE_TABLE_STATES, len(s))).round().astype(int)
    return share_table(DiffusionBlender(agent), s[idx], a[idx])


def run_assist(cfg: AssistConfig, *, agent: DiffusionAgent | None = None, progress: bool = False) -> dict[str, Any]:
    """Run every arm of ``cfg`` on the same held-out seeds; a JSON-ready dict (see the module docstring).

    ``agent``: use this fitted agent instead of fitting one (the ``agent`` facts are then ``{"given": True}``).
    """
    from dexshare.blend import DiffusionBlender
    from dexshare.learn.collect import collect_episodes, seed_offset
    from dexshare.sim import make
    from dexshare.stats import paired_difference, wilson_interval

    t0 = time.perf_counter()
    task = make(cfg.task)
    operator, label = make_operator(cfg, task)
    facts: dict[str, Any] = {"given": True}
    if agent is None:
        agent, facts = fit_expert_agent(
            task, cfg.demos, source=cfg.demo_source, train_steps=cfg.train_steps, seed=cfg.seed
        )
    offset = seed_offset(cfg.seed_set)
    seeds = [offset + i for i in range(cfg.episodes)]
    outcomes: dict[str, np.ndarray] = {}
    rows: list[dict[str, Any]] = []
    table = None
    extra: dict[str, Any] = {}
    if any(a.startswith("share:") for a in cfg.arms):
        table = measured_share_table(task, agent)
        extra["share_table"] = [round(float(x), 4) for x in table]
    for arm in cfg.arms:
        blender, ratio = arm_blender(arm, agent, task.action_size, table)
        t1 = time.perf_counter()
        recs = collect_episodes(task, operator, blender, ratio, len(seeds), seeds=seeds, progress=progress, desc=arm)
        wins = np.array([r.success for r in recs], dtype=bool)
        outcomes[arm] = wins
        ok = [r.steps for r in recs if r.success]
        rows.append(
            {
                "arm": arm,
                "success": round(float(wins.mean()), 4),
                "wins": int(wins.sum()),
                "wilson95": [round(v, 4) for v in wilson_interval(int(wins.sum()), wins.size)],
                "gamma_mean": round(float(np.mean([r.gamma_mean for r in recs])), 4),
                "success_steps": round(float(np.mean(ok)), 1) if ok else None,
                "steps_mean": round(float(np.mean([r.steps for r in recs])), 1),
                "timeouts": sum(1 for r in recs if not r.success and r.steps >= task.horizon),
                "wall_s": round(time.perf_counter() - t1, 1),
            }
        )
        if arm.startswith("share:"):
            g_share = float(arm.partition("*")[0].split(":", 1)[1])
            rows[-1]["k"] = int(DiffusionBlender(agent, share_table=table).k_of(g_share))
    for row in rows:
        for ref, key in (("0", "vs_operator_alone"), ("1", "vs_agent_alone")):
            if ref in outcomes and row["arm"] != ref:
                row[key] = paired_difference(outcomes[row["arm"]], outcomes[ref])
    return {
        "task": cfg.task,
        "operator": label,
        "episodes": cfg.episodes,
        "seeds": [seeds[0], seeds[-1]],
        "seed_set": cfg.seed_set,
        "operator_alone": rows[cfg.arms.index("0")]["success"] if "0" in cfg.arms else None,
        "agent_alone": rows[cfg.arms.index("1")]["success"] if "1" in cfg.arms else None,
        "agent": facts,
        "arms": rows,
        **extra,
        "wall_s": round(time.perf_counter() - t0, 1),
    }
