"""``dexshare tasks``: list the simulated tasks; ``dexshare bench experts``: scripted-expert success and speed."""

from __future__ import annotations

import time

import click
import numpy as np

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


def _steps_range(text: str | None) -> tuple[int, int] | None:
    from dexshare.errors import InvalidFieldError

    if not text:
        return None
    try:
        a, _, b = text.partition("-")
        lo, hi = int(a), int(b or a)
    except ValueError:
        raise InvalidFieldError("--perturb-steps", text, "a range A-B of control steps, 1 <= A <= B") from None
    if not 1 <= lo <= hi:
        raise InvalidFieldError("--perturb-steps", text, "a range A-B of control steps, 1 <= A <= B")
    return lo, hi


def _episode(task, expert, seed: int, perturb: tuple[int, int] | None) -> tuple[bool, int, float, int, str]:
    """One expert episode from seed ``seed`` (after random steps when ``perturb``): success, steps, s, warnings."""
    from dexshare.sim.experts import random_steps

    obs, info = task.reset(seed)
    expert.reset()
    n = 0
    t0 = time.perf_counter()
    done = False
    if perturb is not None:
        rng = np.random.default_rng([seed, 7])
        k = int(rng.integers(perturb[0], perturb[1] + 1))
        obs, info, done = random_steps(task, k, rng)
        n = k
    from dexshare.errors import ExpertInputError

    while not done:
        try:
            action = expert.act(obs, info)
        except ExpertInputError:  # the scene left the task (e.g. an object off the table): a failed episode
            return False, n, time.perf_counter() - t0, sum(info["sim_warnings"].values()), "left_the_task"
        obs, _, terminated, truncated, info = task.step(action)
        n += 1
        done = terminated or truncated
    return bool(info["success"]), n, time.perf_counter() - t0, sum(info["sim_warnings"].values()), expert.phase


@click.command("experts")
@click.option("--episodes", default=50, show_default=True, help="Seeded episodes per task (seeds 0..N-1).")
@click.option("--task", "task_names", multiple=True, help="Task name (repeatable; default: every task).")
@click.option(
    "--perturb-steps",
    default=None,
    help="Also run every seed from a perturbed start: A-B random in-bound actions first (e.g. 5-20).",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_experts(episodes: int, task_names: tuple[str, ...], perturb_steps: str | None, as_json: bool) -> None:
    """Run each task's scripted expert: success rate, mean episode length, physics-inclusive steps per second.

    ``horizon`` is the task's episode limit; ``mean_steps`` the mean control steps until success or the limit;
    ``episode_s_max`` the slowest episode's wall time on one core; ``failed_phases`` the expert's last phase on
    each failed seed (``left_the_task`` when the scene left the task, e.g. an object fell off the table, and the
    expert refused it). With ``--perturb-steps A-B`` every seed is also run after a uniformly drawn number of
    random in-bound actions (``dexshare.sim.experts.random_steps``, seeded by the episode seed) and
    ``success_perturbed`` / ``failed_phases_perturbed`` report those runs (the random steps count in the horizon).
    """
    from dexshare.sim import list_tasks, make

    perturb = _steps_range(perturb_steps)
    one_core()
    rows = []
    for name in task_names or list_tasks():
        task = make(name)
        expert = task.make_expert()
        wins, steps, wall, worst, warnings = 0, 0, 0.0, 0.0, 0
        failed: dict[str, int] = {}
        for seed in range(episodes):
            ok, n, dt, warn, phase = _episode(task, expert, seed, None)
            wins += ok
            steps += n
            wall += dt
            worst = max(worst, dt)
            warnings += warn
            if not ok:
                failed[phase] = failed.get(phase, 0) + 1
        row: dict[str, object] = {
            "task": name,
            "success": round(wins / max(episodes, 1), 4),
            "horizon": task.horizon,
            "mean_steps": round(steps / max(episodes, 1), 1),
            "steps_per_s": round(steps / wall, 1) if wall > 0 else 0.0,
            "episode_s_max": round(worst, 3),
            "sim_warnings": warnings,
            "failed_phases": failed,
        }
        if perturb is not None:
            pwins, pfailed = 0, dict[str, int]()
            for seed in range(episodes):
                ok, _, _, warn, phase = _episode(task, expert, seed, perturb)
                pwins += ok
                row["sim_warnings"] = int(row["sim_warnings"]) + warn  # type: ignore[call-overload]
                if not ok:
                    pfailed[phase] = pfailed.get(phase, 0) + 1
            row["perturb_steps"] = list(perturb)
            row["success_perturbed"] = round(pwins / max(episodes, 1), 4)
            row["failed_phases_perturbed"] = pfailed
        rows.append(row)
        task.close()
    if as_json:
        print_json({"episodes": episodes, "tasks": rows})
        return
    for r in rows:
        extra = f"  perturbed {r['success_perturbed']:.2%}" if perturb is not None else ""
        click.echo(
            f"{r['task']:20s} success {r['success']:.2%}{extra}  mean steps {r['mean_steps']:6.1f}/{r['horizon']}  "
            f"{r['steps_per_s']:8.1f} steps/s  slowest episode {r['episode_s_max']:.3f} s"
        )
