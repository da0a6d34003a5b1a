"""``dexshare bench loop``: the cost of one control step of the collection loop, part by part."""

from __future__ import annotations

import time
from typing import Any

import click

from dexshare.cli._util import dexshare_errors, print_json
from dexshare.cli.learn import OPERATOR_CHOICES, single_core


@click.command("loop")
@click.option("--task", "task_name", default="gripper_drawer", show_default=True)
@click.option("--operator", type=click.Choice(OPERATOR_CHOICES), default="simulated_human", show_default=True)
@click.option("--skill", default="novice", show_default=True)
@click.option("--episodes", default=5, show_default=True, help="Attempts per setting.")
@click.option("--gamma", default=0.5, show_default=True, help="Gamma of the shared-control setting.")
@click.option("--train-steps", default=2000, show_default=True, help="Fit steps of the agent used to blend.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def bench_loop(
    task_name: str, operator: str, skill: str, episodes: int, gamma: float, train_steps: int, as_json: bool
) -> None:
    """Cost of one control step of the collection loop: operator, blend, simulation, recording (one core).

    Collects EPISODES attempts at gamma 0 (identity blender) into a temporary dataset, fits a DiffusionAgent on
    the valid ones, then EPISODES attempts at GAMMA (diffusion blender); reports ms per step of each part.
    """
    import tempfile

    import numpy as np

    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.blend import DiffusionBlender, IdentityBlender
    from dexshare.datasets.lerobot_format import dexshare_features
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.datasets.writer import DatasetWriter
    from dexshare.learn.collect import valid_training_data
    from dexshare.operators.registry import build_operator
    from dexshare.sim import make
    from dexshare.sim.bounds import action_box

    single_core()
    task = make(task_name)
    op = build_operator(operator, task, skill=skill)
    spec = task.spec
    feats = dexshare_features(task.obs_size, task.action_size)

    def timed(root: str, label: str, blender: Any, g: float) -> dict[str, Any]:
        parts = {"operator": 0.0, "blend": 0.0, "sim": 0.0, "record": 0.0}
        steps = 0
        with DatasetWriter(root, fps=round(spec.control_hz), features=feats) as w:
            for e in range(episodes):
                obs, info = task.reset(seed=e)
                op.reset(e)
                blender.reset()
                rng = np.random.default_rng(e)
                while True:
                    t0 = time.perf_counter()
                    out = op.act(obs, info)
                    t1 = time.perf_counter()
                    a_s = blender.blend(out.action, obs, g, rng=rng).action
                    t2 = time.perf_counter()
                    w.add_frame(
                        {
                            "observation.state": obs,
                            "action": a_s,
                            "action.human": out.action,
                            "gamma": g,
                            "observation.hand_keypoints": out.hand_keypoints,
                        }
                    )
                    t3 = time.perf_counter()
                    obs, _, term, trunc, info = task.step(a_s)
                    t4 = time.perf_counter()
                    parts["operator"] += t1 - t0
                    parts["blend"] += t2 - t1
                    parts["record"] += t3 - t2
                    parts["sim"] += t4 - t3
                    steps += 1
                    if term or trunc:
                        break
                t5 = time.perf_counter()
                w.end_episode(task=spec.description, success=bool(info["success"]), mode=label, operator=operator)
                parts["record"] += time.perf_counter() - t5
        total = sum(parts.values())
        return {
            "setting": label,
            "gamma": g,
            "steps": steps,
            "steps_per_s": round(steps / total, 1),
            **{f"ms_per_step_{k}": round(v / steps * 1e3, 3) for k, v in parts.items()},
        }

    with tempfile.TemporaryDirectory() as tmp:
        rows = [timed(f"{tmp}/human", "human", IdentityBlender(task.action_size), 0.0)]
        s, a, ends, _ = valid_training_data(DexshareDataset(f"{tmp}/human"))
        agent = DiffusionAgent(DiffusionConfig())
        agent.fit(s, a, ends, steps=train_steps, action_bounds=action_box(task))
        rows.append(timed(f"{tmp}/shared", "shared", DiffusionBlender(agent), float(gamma)))
    result = {"task": task_name, "operator": f"{operator}:{skill}", "episodes": episodes, "results": rows}
    if as_json:
        print_json(result)
        return
    for r in rows:
        click.echo(
            f"{task_name} {r['setting']:6s} gamma={r['gamma']}: {r['steps_per_s']} steps/s; ms per step: operator "
            f"{r['ms_per_step_operator']}, blend {r['ms_per_step_blend']}, sim {r['ms_per_step_sim']}, "
            f"record {r['ms_per_step_record']}"
        )
