"""``dexshare collect / train / study / downstream``: collection runs, agent training, the study, downstream."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json, unit_numbers
from dexshare.learn.collect import ASSIST_CONSENSUS, DEFAULT_ASSIST, SEED_SETS
from dexshare.learn.loop import AGENT_IDLE_WINDOW, AGENT_OBS_HORIZON, GAMMA_MAPS, RETRAIN_MODES
from dexshare.operators.registry import TASK_OPERATORS

OPERATOR_CHOICES = TASK_OPERATORS


def parse_gamma(value: str, *, allow_zero: bool = True) -> float | str:
    """A γ option: a number in [0, 1] (or (0, 1] without ``allow_zero``), or an arbitration (``ARBITRATIONS``)."""
    from dexshare.errors import InvalidGammaError
    from dexshare.learn.collect import ARBITRATIONS

    names = ", ".join(repr(a) for a in ARBITRATIONS)
    if value in ARBITRATIONS:
        return value
    try:
        g = float(value)
    except ValueError:
        raise InvalidGammaError(value, expected=f"a number in [0, 1], {names}") from None
    lo_ok = g >= 0.0 if allow_zero else g > 0.0
    if not (lo_ok and g <= 1.0):
        raise InvalidGammaError(value, expected=("[0, 1]" if allow_zero else "(0, 1]") + f", {names}")
    return g


def parse_gammas(value: str) -> tuple[float, ...]:
    """A comma-separated γ sweep: numbers in [0, 1] (StudyConfig checks that 0 and 1 are in it)."""
    from dexshare.errors import InvalidGammaError

    expected = "comma-separated numbers in [0, 1], e.g. 0,0.5,1"
    return unit_numbers(value, lambda part: InvalidGammaError(part, expected=expected))


def single_core() -> None:
    """One thread for numpy and torch (torch imported first, so that its intra-op pool is limited too)."""
    import torch  # noqa: F401  (one_core limits the threads of an already imported torch)

    one_core()


def loop_options(command: Any = None, **defaults: Any) -> Any:
    """The options of Algorithm 1 that ``study`` and ``demo`` share: rounds, attempts, γ, evaluation, training, seed.

    Used bare (``@loop_options``) or with a command's own defaults by parameter name
    (``@loop_options(gamma="0.5", consensus=8)``).
    """
    if command is None:
        return lambda cmd: loop_options(cmd, **defaults)
    d: dict[str, Any] = {
        "gamma": DEFAULT_ASSIST,
        "eval_episodes": 30,
        "consensus": ASSIST_CONSENSUS,
        "prior_episodes": 0,
    }
    unknown = set(defaults) - set(d)
    if unknown:
        raise TypeError(f"loop_options: no defaults for {sorted(unknown)}; valid: {sorted(d)}")
    d |= defaults
    options = (
        click.option("--rounds", default=3, show_default=True, help="Rounds, round 0 (gamma 0) included."),
        click.option("--episodes", default=10, show_default=True, help="Attempts per round."),
        click.option(
            "--gamma",
            default=d["gamma"],
            show_default=True,
            help="Assisted gamma in (0, 1], 'auto', 'confidence' or 'outcome' (learned from the loop's attempts).",
        ),
        click.option(
            "--eval-episodes",
            default=d["eval_episodes"],
            show_default=True,
            help="Held-out attempts per evaluated gamma.",
        ),
        click.option(
            "--seed-set",
            type=click.Choice(SEED_SETS),
            default="heldout",
            show_default=True,
            help="Evaluation seeds: heldout (reported figures) or calibration (to choose a setting on).",
        ),
        click.option("--train-steps", default=0, show_default=True, help="First fit steps (0: the agent's 10000)."),
        click.option("--finetune-steps", default=0, show_default=True, help="Fine-tune steps (0: the agent's 2000)."),
        click.option(
            "--retrain",
            type=click.Choice(RETRAIN_MODES),
            default="finetune",
            show_default=True,
            help="After round 0: fine-tune the agent (finetune) or fit a fresh one (refit) on all valid data.",
        ),
        click.option("--agent-hidden", default=0, show_default=True, help="Agent MLP width (0: the agent's 256)."),
        click.option(
            "--consensus",
            default=d["consensus"],
            show_default=True,
            help="Blends per assisted step whose medoid is executed (the blenders' consensus).",
        ),
        click.option(
            "--action-smoothing",
            default=0,
            show_default=True,
            help="Moving-average window (odd, steps) of the agent's training actions (0: none).",
        ),
        click.option(
            "--idle-window",
            default=AGENT_IDLE_WINDOW,
            show_default=True,
            help="Pauses of this many frames are dropped from the agent's training samples (0: keep every frame).",
        ),
        click.option(
            "--prior",
            type=click.Path(file_okay=False),
            default=None,
            help="Dataset of earlier demonstrations of the task whose successful episodes join every training.",
        ),
        click.option(
            "--prior-episodes",
            default=d["prior_episodes"],
            show_default=True,
            help="Instead of --prior, first collect this many successful attempts at --prior-skill alone (OUT/prior).",
        ),
        click.option("--prior-skill", default="expert", show_default=True, help="Skill of the --prior-episodes."),
        click.option("--seed", default=0, show_default=True),
    )
    for option in reversed(options):
        command = option(command)
    return command


def _stderr_log(line: str) -> None:
    click.echo(line, err=True)


def _default_out(kind: str) -> Path:
    return Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"


# ---------------------------------------------------------------------------------------------- collect
@click.command()
@click.option("--task", default="gripper_drawer", show_default=True, help="Simulated task (dexshare tasks).")
@click.option("--operator", type=click.Choice(OPERATOR_CHOICES), default="noisy_expert", show_default=True)
@click.option("--skill", default=None, help="Operator skill level (expert, novice).")
@click.option(
    "--gamma",
    default="0",
    show_default=True,
    help="Agent's share: a number in [0, 1], 'auto', 'confidence' or 'outcome' (with --arbitration).",
)
@click.option("--agent", "agent_dir", type=click.Path(file_okay=False), default=None, help="Agent checkpoint.")
@click.option(
    "--arbitration",
    "arbitration",
    type=click.Path(dir_okay=False),
    default=None,
    help="The outcome schedule a loop saved for this task and agent (RUN/arbitration.json), for --gamma outcome.",
)
@click.option("--episodes", default=10, show_default=True, help="Attempts.")
@click.option("--round", "rnd", default=0, show_default=True, help="Round number stored with the episodes.")
@click.option("--seed", default=0, show_default=True, help="Attempt i uses seed SEED + i.")
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Dataset folder (appended to).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def collect(
    task: str,
    operator: str,
    skill: str | None,
    gamma: str,
    agent_dir: str | None,
    arbitration: str | None,
    episodes: int,
    rnd: int,
    seed: int,
    out: str,
    as_json: bool,
) -> None:
    """Collect episodes with an operator, optionally sharing control with an agent, into a LeRobot dataset.

    gamma 0 without --agent: the operator alone (identity blender). Otherwise the agent checkpoint
    (a DiffusionAgent: diffusion blending; another agent: linear blending) shares control at gamma.
    gamma outcome: the schedule a loop learned for this task and agent (--arbitration) picks every attempt's
    gamma and goes on learning from the attempts; one made for another task or agent is refused.
    The options, and that OUT can be written (and, if it holds a dataset, opened), are checked before the
    first episode.
    """
    from dexshare.agents import DiffusionAgent, load_agent
    from dexshare.blend import IdentityBlender, LinearBlender
    from dexshare.datasets.writer import check_writable
    from dexshare.errors import InvalidFieldError
    from dexshare.learn.collect import collect_episodes, make_assist, make_ratio, task_writer
    from dexshare.learn.metrics import summarize
    from dexshare.operators.registry import build_operator
    from dexshare.sim import make

    g = parse_gamma(gamma)
    if rnd < 0:
        raise InvalidFieldError("--round", rnd, "an integer >= 0 (the joint-learning round)")
    if episodes < 0:
        raise InvalidFieldError("--episodes", episodes, "an integer >= 0 (attempts)")
    check_writable(Path(out))
    t = make(task)
    op = build_operator(operator, t, skill=skill, seed=seed)
    agent = None
    if agent_dir is not None:
        agent = load_agent(agent_dir)
    if g != 0.0 and agent is None:
        raise InvalidFieldError("--agent", None, f"an agent checkpoint folder when --gamma is {gamma} (not 0)")
    schedule = None
    if (g == "outcome") != (arbitration is not None):
        raise InvalidFieldError("--arbitration", arbitration, "a schedule file with --gamma outcome, and only then")
    if g == "outcome":
        from dexshare.blend import OutcomeSchedule

        if not isinstance(agent, DiffusionAgent):
            raise InvalidFieldError("--agent", agent_dir, "a DiffusionAgent checkpoint for --gamma outcome")
        assert arbitration is not None
        schedule = OutcomeSchedule.load(arbitration, task=task, agent_digest=agent.weights_digest())
        schedule.new_agent()  # its evidence was gathered before this agent's training, as the loop's next round
    blender: Any
    if agent is None or g == 0.0:
        blender = IdentityBlender(t.action_size)
    elif isinstance(agent, DiffusionAgent):
        blender = make_assist(g, agent, schedule=schedule)[0]
    elif g == "confidence":
        raise InvalidFieldError("--agent", agent_dir, "a DiffusionAgent checkpoint for --gamma confidence")
    else:
        blender = LinearBlender(agent)
    ratio = schedule if schedule is not None else make_ratio(g, agent if isinstance(agent, DiffusionAgent) else None)
    spec = t.spec
    name = operator + (f":{skill}" if skill else "")
    with task_writer(t, out) as writer:
        records = collect_episodes(
            t, op, blender, ratio, episodes, writer=writer, round_index=rnd, seed=seed, operator_name=name
        )
    stats = summarize(records, spec.control_hz)
    result = {"task": task, "operator": name, "gamma": g, "dataset": out, **stats.to_dict()}
    if as_json:
        print_json(result)
        return
    click.echo(
        f"{stats.episodes} episodes into {out}: success {stats.success_rate:.0%}, horizon {stats.horizon}, "
        f"collection speed {stats.collection_speed:.1f} episodes/h"
    )


# ---------------------------------------------------------------------------------------------- train
@click.command()
@click.option("--dataset", type=click.Path(exists=True, file_okay=False), required=True)
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Checkpoint folder to write.")
@click.option("--kind", type=click.Choice(["diffusion", "bc", "bc_rnn"]), default="diffusion", show_default=True)
@click.option(
    "--finetune",
    "base",
    type=click.Path(exists=True, file_okay=False),
    default=None,
    help="Fine-tune this checkpoint instead of fitting from scratch.",
)
@click.option("--steps", default=0, show_default=True, help="Optimisation steps (0: the agent's default).")
@click.option("--seed", default=0, show_default=True)
@click.option(
    "--task",
    "task_name",
    default=None,
    help="The dataset's task: a fit keeps its action box (dexshare.sim.bounds). Default: no box.",
)
@click.option("--all-episodes", is_flag=True, help="Fit on every episode, labelled or not (as lerobot-record writes).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def train(dataset: str, out: str, kind: str, base: str | None, steps: int, seed: int, task_name: str | None,
          all_episodes: bool, as_json: bool) -> None:  # fmt: skip
    """Fit (or fine-tune) an agent on a dataset's valid (successful) episodes and save a checkpoint.

    --steps, --out (writable, not a file, no foreign files) and --task are checked before any data is read.
    """
    from dexshare.agents import AGENTS, load_agent
    from dexshare.agents.base import check_checkpoint_target
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.errors import InvalidFieldError
    from dexshare.learn.collect import valid_training_data
    from dexshare.sim import make
    from dexshare.sim.bounds import action_box

    if steps < 0:
        raise InvalidFieldError("steps", steps, "an integer >= 0 (0: the agent's default)")
    check_checkpoint_target(out)  # before any training: a read-only or occupied --out fails now
    box = None if task_name is None else action_box(make(task_name))
    single_core()
    ds = DexshareDataset(dataset)
    s, a, ends, valid = valid_training_data(ds, successful_only=not all_episodes)
    if base is not None:
        agent = load_agent(base)
        res = agent.finetune(s, a, ends, steps=steps or None)
        mode = "finetune"
    else:
        cls = AGENTS.get(kind)
        agent = cls(cls.config_cls(seed=seed))
        res = agent.fit(s, a, ends, steps=steps or None, action_bounds=box)
        mode = "fit"
    agent.save(out)
    result = {
        "dataset": dataset,
        "checkpoint": out,
        "kind": agent.kind,
        "mode": mode,
        "valid_episodes": len(valid),
        "episodes": ds.num_episodes,
        "samples": res.samples,
        "steps": res.steps,
        "loss_first": res.loss_first,
        "loss_last": res.loss_last,
        "wall_s": res.wall_s,
    }
    if as_json:
        print_json(result)
        return
    click.echo(
        f"{mode} {agent.kind} on {len(valid)}/{ds.num_episodes} valid episodes ({res.samples} frames), "
        f"{res.steps} steps, loss {res.loss_first:.3f} -> {res.loss_last:.3f}; saved {out}"
    )


# ---------------------------------------------------------------------------------------------- study
@click.command()
@click.option("--task", default="gripper_drawer", show_default=True)
@click.option("--operator", type=click.Choice(OPERATOR_CHOICES), default="simulated_human", show_default=True)
@click.option(
    "--skills",
    default=None,
    help="Comma-separated skill levels (default: typical,expert for simulated_human, novice,expert otherwise).",
)
@click.option(
    "--eval-gammas",
    default="0,0.25,0.5,0.75,1",
    show_default=True,
    help="The gamma sweep evaluated after every round (must hold 0 and 1; a named --gamma is added to it).",
)
@loop_options
@click.option(
    "--obs-horizon",
    default=AGENT_OBS_HORIZON,
    show_default=True,
    help="States the agent is conditioned on (1: the current one).",
)
@click.option(
    "--gamma-map",
    type=click.Choice(GAMMA_MAPS),
    default="steps",
    show_default=True,
    help="k = round(gamma K) (steps), or the k that leaves the human 1 - gamma, measured per agent (share).",
)
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Run folder (default runs/study-...).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@click.option("--quiet", is_flag=True, help="No progress bars.")
@dexshare_errors
def study(
    task: str,
    operator: str,
    skills: str | None,
    eval_gammas: str,
    rounds: int,
    episodes: int,
    gamma: str,
    eval_episodes: int,
    seed_set: str,
    train_steps: int,
    finetune_steps: int,
    retrain: str,
    agent_hidden: int,
    consensus: int,
    action_smoothing: int,
    idle_window: int,
    prior: str | None,
    seed: int,
    obs_horizon: int,
    gamma_map: str,
    prior_episodes: int,
    prior_skill: str,
    out: str | None,
    as_json: bool,
    quiet: bool,
) -> None:
    """The simulated user study of one task: assisted vs unassisted at two skill levels, success vs gamma per round.

    Each skill level runs Algorithm 1 (round 0 at gamma 0, then assisted rounds, fine-tuning on all valid data);
    after every round the operator is evaluated on the same held-out seeds at every gamma of EVAL_GAMMAS (and at
    a named GAMMA). Writes OUT/<skill>/{dataset,agent}, OUT/prior (with --prior-episodes), OUT/report.html and
    OUT/study.json.
    """
    from dexshare.experiments.report import COMPARISON_HEADER, ROUND_HEADER, comparison_rows, round_rows, write_report
    from dexshare.experiments.report import joint_learning_figures as figures
    from dexshare.experiments.study import StudyConfig, run_study

    single_core()
    if skills is None:
        skills = "typical,expert" if operator == "simulated_human" else "novice,expert"
    cfg = StudyConfig(
        task=task,
        operator=operator,
        skills=tuple(s for s in skills.split(",") if s),
        gammas=parse_gammas(eval_gammas),
        rounds=rounds,
        episodes=episodes,
        gamma=parse_gamma(gamma, allow_zero=False),
        eval_episodes=eval_episodes,
        seed_set=seed_set,
        train_steps=train_steps,
        finetune_steps=finetune_steps,
        retrain=retrain,
        agent_hidden=agent_hidden,
        consensus=consensus,
        action_smoothing=action_smoothing,
        idle_window=idle_window,
        prior=prior,
        prior_episodes=prior_episodes,
        prior_skill=prior_skill,
        seed=seed,
        obs_horizon=obs_horizon,
        gamma_map=gamma_map,
    )
    folder = Path(out) if out else _default_out(f"study-{task}")
    res = run_study(cfg, folder, progress=not quiet, log=None if quiet else _stderr_log)
    data = res.to_dict()
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "study.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    tables: list[Any] = []
    figs: list[Any] = []
    for s in res.skills:
        tables.append(
            (
                f"{s.skill}: assisted (γ = {cfg.gamma}) vs unassisted",
                COMPARISON_HEADER,
                comparison_rows(s.assisted, s.unassisted),
            )
        )
        tables.append((f"{s.skill}: rounds", ROUND_HEADER, round_rows(s.run.rounds)))
        figs += figures(s.run.rounds, s.skill)
    write_report(
        folder / "report.html",
        f"dexshare study: {task}",
        tables=tables,
        figures=figs,
        details=json.dumps(data["config"], indent=1),
    )
    if as_json:
        print_json(data | {"out": str(folder)})
        return
    for s in res.skills:
        click.echo(
            f"{task} {operator}:{s.skill}: success {s.unassisted.success_rate:.0%} -> {s.assisted.success_rate:.0%} "
            f"(gain {s.success_gain:+.0%}), horizon ratio {s.horizon_ratio}, speed ratio {s.speed_ratio}, "
            f"autonomy {s.autonomy.success_rate:.0%}, success per round {list(s.success_per_round)}"
        )
    click.echo(f"report: {folder / 'report.html'}")


# ---------------------------------------------------------------------------------------------- downstream
@click.command()
@click.option("--task", default="gripper_drawer", show_default=True)
@click.option("--operator", type=click.Choice(OPERATOR_CHOICES), default="simulated_human", show_default=True)
@click.option("--skill", default=None, help="Skill level (default: typical for simulated_human, novice otherwise).")
@click.option("--human-episodes", default=40, show_default=True, help="Valid episodes of the human-only set.")
@click.option("--mixed-human", default=10, show_default=True, help="Valid human episodes of the mixed set.")
@click.option("--mixed-shared", default=30, show_default=True, help="Valid shared-control episodes of the mixed set.")
@click.option("--gamma", default=DEFAULT_ASSIST, show_default=True, help="Gamma of the shared-control collection.")
@click.option("--eval-episodes", default=50, show_default=True, help="Held-out attempts per policy.")
@click.option("--train-steps", default=0, show_default=True, help="Fit steps per policy (0: 10000).")
@click.option("--agents", default="bc,bc_rnn,diffusion", show_default=True)
@click.option("--horizon", default=0, show_default=True, help="Episode limit (0: the task's default).")
@click.option("--seed", default=0, show_default=True)
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Run folder.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@click.option("--quiet", is_flag=True, help="No progress bars.")
@dexshare_errors
def downstream(
    task: str,
    operator: str,
    skill: str | None,
    human_episodes: int,
    mixed_human: int,
    mixed_shared: int,
    gamma: str,
    eval_episodes: int,
    train_steps: int,
    agents: str,
    horizon: int,
    seed: int,
    out: str | None,
    as_json: bool,
    quiet: bool,
) -> None:
    """Policies (BC, BC-RNN, diffusion) trained on 40 human-only vs 10 human + 30 shared-control episodes.

    Episode counts are valid (successful) episodes; each policy acts alone on held-out seeds.
    """
    from dexshare.experiments.study import DownstreamConfig, run_downstream

    single_core()
    if skill is None:
        skill = "typical" if operator == "simulated_human" else "novice"
    cfg = DownstreamConfig(
        task=task,
        operator=operator,
        skill=skill,
        human_episodes=human_episodes,
        mixed_human=mixed_human,
        mixed_shared=mixed_shared,
        gamma=parse_gamma(gamma, allow_zero=False),
        agents=tuple(a for a in agents.split(",") if a),
        eval_episodes=eval_episodes,
        train_steps=train_steps,
        horizon=horizon,
        seed=seed,
    )
    folder = Path(out) if out else _default_out(f"downstream-{task}")
    res = run_downstream(cfg, folder, progress=not quiet, log=None if quiet else _stderr_log)
    data = res.to_dict() | {"out": str(folder)}
    (folder / "downstream.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    if as_json:
        print_json(data)
        return
    for kind, by_ds in res.policies.items():
        line = ", ".join(f"{name} {s.success_rate:.0%}" for name, s in by_ds.items())
        click.echo(f"{task} {kind}: {line} (gap {res.gap[kind]:+.2f})")
