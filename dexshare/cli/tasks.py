"""``dexshare tasks``: list the simulated tasks; ``dexshare bench experts``: scripted-expert success and speed."""

from __future__ import annotations

import time

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line instead of a table.")
@dexshare_errors
def tasks(as_json: bool) -> None:
    """List the simulated tasks: robot, observation and action sizes, horizon, control and physics rates."""
    from dexshare.sim import list_tasks, make

    rows = []
    for name in list_tasks():
        task = make(name)
        rows.append(task.spec.to_dict())
        task.close()
    if as_json:
        print_json({"tasks": rows})
        return
    click.echo(f"{'name':20s} {'robot':14s} {'obs':>4s} {'act':>4s} {'horizon':>7s} {'control/physics Hz':>19s}")
    for r in rows:
        rates = f"{r['control_hz']:g}/{r['physics_hz']:g}"
        click.echo(
            f"{r['name']:20s} {r['robot']:14s} {r['obs_size']:4d} {r['action_size']:4d} {r['horizon']:7d} {rates:>19s}"
        )


@click.command("experts")
@click.option("--episodes", default=50, show_default=True, help="Seeded episodes per task (seeds 0..N-1).")
@click.option("--task", "task_names", multiple=True, help="Task name (repeatable; default: every task).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_experts(episodes: int, task_names: tuple[str, ...], as_json: bool) -> None:
    """Run each task's scripted expert: success rate, mean episode length, physics-inclusive steps per second.

    ``horizon`` is the task's episode limit; ``mean_steps`` the mean control steps until success or the limit;
    ``episode_s_max`` the slowest episode's wall time on one core.
    """
    from dexshare.sim import list_tasks, make

    one_core()
    rows = []
    for name in task_names or list_tasks():
        task = make(name)
        expert = task.make_expert()
        wins, steps, wall, worst, warnings = 0, 0, 0.0, 0.0, 0
        for seed in range(episodes):
            obs, info = task.reset(seed)
            expert.reset()
            t0 = time.perf_counter()
            n = 0
            while True:
                obs, _, terminated, truncated, info = task.step(expert.act(obs, info))
                n += 1
                if terminated or truncated:
                    break
            dt = time.perf_counter() - t0
            wins += bool(info["success"])
            steps += n
            wall += dt
            worst = max(worst, dt)
            warnings += sum(info["sim_warnings"].values())
        rows.append(
            {
                "task": name,
                "success": round(wins / max(episodes, 1), 4),
                "horizon": task.horizon,
                "mean_steps": round(steps / max(episodes, 1), 1),
                "steps_per_s": round(steps / wall, 1) if wall > 0 else 0.0,
                "episode_s_max": round(worst, 3),
                "sim_warnings": warnings,
            }
        )
        task.close()
    if as_json:
        print_json({"episodes": episodes, "tasks": rows})
        return
    for r in rows:
        click.echo(
            f"{r['task']:20s} success {r['success']:.2%}  mean steps {r['mean_steps']:6.1f}/{r['horizon']}  "
            f"{r['steps_per_s']:8.1f} steps/s  slowest episode {r['episode_s_max']:.3f} s"
        )
