"""``dexshare bench blend`` and ``dexshare bench train``: shared-control benchmarks (one JSON line each)."""

from __future__ import annotations

import time

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json


@click.command("blend")
@click.option("--state-dim", default=38, show_default=True, help="State dimension S of the agent.")
@click.option("--action-dim", default=22, show_default=True, help="Action dimension D (22 = dexterous hand).")
@click.option("--repeats", default=200, show_default=True, help="Timed blend calls per run (5 runs per row).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_blend(state_dim: int, action_dim: int, repeats: int, as_json: bool) -> None:
    """Blending time per action: linear and diffusion blenders, γ in {0.25, 0.5, 0.75, 1}, batch 1 and 64.

    The agent is the default DiffusionAgent (K = 50, 4 x 128 softplus MLP) after a short fit (200 steps) on
    synthetic smooth demos; the time does not depend on how well it is trained. One torch / BLAS thread.
    ``ms_per_action`` is the time of one blend call divided by the batch size, best of 5 runs of
    ``--repeats`` calls (a quarter as many at batch 64).
    """
    import numpy as np
    import torch

    from dexshare.agents import DiffusionAgent
    from dexshare.agents.synthetic import smooth_demos
    from dexshare.blend import DiffusionBlender, LinearBlender

    one_core()
    torch.set_num_threads(1)
    s, a, ends = smooth_demos(episodes=4, length=100, state_dim=state_dim, action_dim=action_dim, seed=0)
    agent = DiffusionAgent()
    agent.fit(s, a, ends, steps=200)
    rng = np.random.default_rng(0)
    rows: list[dict[str, object]] = []
    for name, blender in (("linear", LinearBlender(agent)), ("diffusion", DiffusionBlender(agent))):
        for batch in (1, 64):
            idx = rng.integers(0, len(s), batch)
            state, a_h = (s[idx[0]], a[idx[0]]) if batch == 1 else (s[idx], a[idx])
            for gamma in (0.25, 0.5, 0.75, 1.0):
                for _ in range(20):
                    blender.blend(a_h, state, gamma, rng=rng)
                n = max(1, repeats if batch == 1 else repeats // 4)
                best = float("inf")
                for _ in range(5):  # best of 5 runs of n calls (as timeit advises: other load only adds time)
                    t0 = time.perf_counter()
                    for _ in range(n):
                        blender.blend(a_h, state, gamma, rng=rng)
                    best = min(best, (time.perf_counter() - t0) / n)
                ms = best * 1e3 / batch
                rows.append({"blender": name, "gamma": gamma, "K": agent.steps, "batch": batch, "ms_per_action": ms})
    if as_json:
        print_json({"results": rows})
        return
    for r in rows:
        click.echo(
            f"{r['blender']:9s} gamma={r['gamma']:.2f} K={r['K']} batch={r['batch']:3d} {r['ms_per_action']:.4f} ms"
        )


@click.command("train")
@click.option("--demos", default=10, show_default=True, help="Synthetic demonstrations.")
@click.option("--length", default=300, show_default=True, help="Steps per demonstration.")
@click.option("--steps", default=None, type=int, help="Optimisation steps (default: the config's default).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_train(demos: int, length: int, steps: int | None, as_json: bool) -> None:
    """Wall time of a default DiffusionAgent fit and its optimisation steps per second.

    Data: ``dexshare.agents.synthetic.smooth_demos`` (random smooth state trajectories, 38-D states, 22-D
    actions, a fixed learnable function of the state change). One core; the default config trains with one
    torch thread.
    """
    import torch  # imported before timing: the figure is the fit, not the one-off torch import

    from dexshare.agents import DiffusionAgent
    from dexshare.agents.synthetic import smooth_demos

    one_core()
    torch.set_num_threads(1)
    s, a, ends = smooth_demos(episodes=demos, length=length, seed=0)
    agent = DiffusionAgent()
    t0 = time.perf_counter()
    result = agent.fit(s, a, ends, steps=steps)
    wall = time.perf_counter() - t0
    row = {
        "steps_per_s": result.steps / result.wall_s,
        "fit_wall_s": wall,
        "steps": result.steps,
        "batch_size": agent.config.batch_size,
        "demos": demos,
        "samples": result.samples,
        "loss_first": result.loss_first,
        "loss_last": result.loss_last,
    }
    if as_json:
        print_json(row)
        return
    click.echo(
        f"default fit: {row['steps']} steps (batch {row['batch_size']}) on {demos} demos x {length} steps in "
        f"{wall:.1f} s ({row['steps_per_s']:.0f} steps/s); loss {result.loss_first:.3f} -> {result.loss_last:.3f}"
    )


@click.command("influence")
@click.option("--dataset", type=click.Path(exists=True, file_okay=False), required=True, help="A dexshare dataset.")
@click.option("--agent", "agent_dir", type=click.Path(exists=True, file_okay=False), default=None, help="Checkpoint.")
@click.option("--gammas", default="0.1,0.25,0.4,0.5,0.75", show_default=True, help="Comma-separated γ values.")
@click.option("--states", default=40, show_default=True, help="Valid-episode frames used (evenly spaced).")
@click.option("--draws", default=5, show_default=True, help="Noise draws per state.")
@click.option("--train-steps", default=0, show_default=True, help="Fit steps without --agent (0: 10000).")
@click.option(
    "--task", "task_name", default=None, help="Without --agent: the dataset's task, whose action box the fit keeps."
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line per γ.")
@dexshare_errors
def bench_influence(
    dataset: str,
    agent_dir: str | None,
    gammas: str,
    states: int,
    draws: int,
    train_steps: int,
    task_name: str | None,
    as_json: bool,
) -> None:
    """How much of the human's action survives diffusion blending at each γ (linear blending keeps 1 - γ).

    The agent is the checkpoint given, or a default DiffusionAgent (the loop's state history) fitted here on the
    dataset's valid episodes. ``influence`` is the mean derivative of each shared-action component with respect
    to the same human component (``dexshare.blend.human_influence``) on evenly spaced frames of the valid
    episodes, around the recorded human actions; ``wrist_mean`` averages the six wrist components.
    """
    import numpy as np

    from dexshare.agents import DiffusionAgent, DiffusionConfig, load_agent
    from dexshare.blend import DiffusionBlender, human_influence
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.errors import InvalidFieldError
    from dexshare.learn.collect import valid_training_data
    from dexshare.learn.loop import AGENT_OBS_HORIZON

    try:
        gs = [float(g) for g in gammas.split(",") if g.strip()]
    except ValueError:
        raise InvalidFieldError("--gammas", gammas, "comma-separated numbers in [0, 1]") from None
    one_core()
    ds = DexshareDataset(dataset)
    s, a, ends, valid = valid_training_data(ds)
    if agent_dir is not None:
        agent = load_agent(agent_dir)
        if not isinstance(agent, DiffusionAgent):
            raise InvalidFieldError("--agent", agent_dir, "a DiffusionAgent checkpoint")
    else:
        box = None
        if task_name is not None:
            from dexshare.sim import make
            from dexshare.sim.bounds import action_box

            box = action_box(make(task_name))
        agent = DiffusionAgent(DiffusionConfig(obs_horizon=AGENT_OBS_HORIZON))
        agent.fit(s, a, ends, steps=train_steps or None, action_bounds=box)
    human = ds.frames(valid, ["action.human"])["action.human"]
    idx = np.linspace(0, len(s) - 1, min(states, len(s))).round().astype(int)
    blender = DiffusionBlender(agent)
    for g in gs:
        inf = human_influence(blender, s[idx], human[idx], g, draws=draws)
        row = {
            "dataset": dataset,
            "gamma": g,
            "k": int(blender.k_of(g)),
            "K": blender.steps,
            "linear_would_keep": round(1.0 - g, 3),
            "wrist_mean": round(float(np.mean(inf[:6])), 4),
            "influence": [round(float(x), 4) for x in inf],
            "states": int(idx.size),
            "valid_episodes": len(valid),
        }
        if as_json:
            print_json(row)
        else:
            click.echo(f"γ = {g} (k = {row['k']}): the human keeps {row['wrist_mean']:.2f} of the wrist motion")
