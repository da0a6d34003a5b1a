"""``dexshare bench assist``: assistance arms on the same held-out seeds (:mod:`dexshare.experiments.assist`)."""

from __future__ import annotations

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json
from dexshare.experiments.assist import ASSIST_OPERATORS, DEMO_SOURCES, SEED_SETS


@click.command("assist")
@click.option("--task", default="gripper_pick_place", show_default=True, help="Simulated task (dexshare tasks).")
@click.option("--operator", type=click.Choice(ASSIST_OPERATORS), default="simulated_human", show_default=True)
@click.option("--skill", default="typical", show_default=True, help="Skill level (simulated_human, noisy_expert).")
@click.option("--epsilon", default=0.6, show_default=True, help="ε of the noisy_pilot operator.")
@click.option(
    "--reaction-time",
    type=float,
    default=None,
    help="Override the simulated_human's reaction time [s] (default: its skill level's).",
)
@click.option(
    "--arms",
    default="0,0.1,0.25,0.5,auto,confidence,1",
    show_default=True,
    help=(
        "Comma-separated arms: γ in [0, 1], auto, confidence, confidence:G, confidence/F (floor F), "
        "confidence@R (support radius R), confidence@RxM (over M demonstrations) or confidence@off, share:G; "
        "any but 0 with *N: the medoid of N blends per step (consensus), e.g. '0.5*8'."
    ),
)
@click.option(
    "--seed-set",
    type=click.Choice(SEED_SETS),
    default="heldout",
    show_default=True,
    help="Held-out evaluation seeds, or the calibration seeds (disjoint) to choose a setting on.",
)
@click.option("--episodes", default=30, show_default=True, help="Held-out seeds per arm (the same in every arm).")
@click.option("--demos", default=20, show_default=True, help="Expert episodes the agent is fitted on.")
@click.option(
    "--demo-source",
    type=click.Choice(DEMO_SOURCES),
    default="auto",
    show_default=True,
    help="The task's scripted expert, the SimulatedHuman at skill expert, or auto (the operator's kind).",
)
@click.option(
    "--agent",
    "agent_dir",
    type=click.Path(exists=True, file_okay=False),
    default=None,
    help="A DiffusionAgent checkpoint to use instead of fitting one.",
)
@click.option("--save-agent", type=click.Path(file_okay=False), default=None, help="Save the fitted agent here.")
@click.option("--train-steps", default=0, show_default=True, help="Agent fit steps (0: the default, 10000).")
@click.option("--seed", default=0, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_assist(
    task: str,
    operator: str,
    skill: str,
    epsilon: float,
    reaction_time: float | None,
    arms: str,
    seed_set: str,
    episodes: int,
    demos: int,
    demo_source: str,
    agent_dir: str | None,
    save_agent: str | None,
    train_steps: int,
    seed: int,
    as_json: bool,
) -> None:
    """Success per assistance arm, Wilson 95 % intervals, paired differences from the operator and the agent alone.

    The agent is ``--agent``, or a default DiffusionAgent fitted on ``--demos`` expert episodes (the task's
    action box, the loop's state history); every arm runs the operator on the same held-out seeds. One core.
    """
    from dexshare.agents import DiffusionAgent, load_agent
    from dexshare.errors import InvalidFieldError
    from dexshare.experiments.assist import AssistConfig, fit_expert_agent, run_assist
    from dexshare.sim import make

    cfg = AssistConfig(
        task=task,
        operator=operator,
        skill=skill,
        epsilon=epsilon,
        reaction_time_s=reaction_time,
        arms=tuple(arms.split(",")),
        episodes=episodes,
        seed_set=seed_set,
        demos=demos,
        demo_source=demo_source,
        train_steps=train_steps,
        seed=seed,
    )
    one_core()
    agent: DiffusionAgent | None = None
    facts: dict[str, object] = {"checkpoint": agent_dir}
    if agent_dir is not None:
        loaded = load_agent(agent_dir)
        if not isinstance(loaded, DiffusionAgent):
            raise InvalidFieldError("--agent", agent_dir, "a DiffusionAgent checkpoint")
        agent = loaded
    elif save_agent is not None:
        agent, facts = fit_expert_agent(make(task), demos, source=cfg.demo_source, train_steps=train_steps, seed=seed)
        agent.save(save_agent)
        facts["checkpoint"] = save_agent
    result = run_assist(cfg, agent=agent)
    if agent is not None:
        result["agent"] = facts
    if as_json:
        print_json(result)
        return
    click.echo(f"{result['task']} {result['operator']}: {result['episodes']} seeds per arm")
    for r in result["arms"]:
        lo, hi = r["wilson95"]
        paired = r.get("vs_operator_alone")
        extra = f"  vs alone {paired['diff']:+.2f} {paired['ci95']}" if paired else ""
        click.echo(f"  {r['arm']:>12s}: {r['success']:.2f} [{lo:.2f}, {hi:.2f}]  gamma {r['gamma_mean']:.2f}{extra}")
