"""``dexshare bench autonomy``: how well the loop's diffusion agent acts alone, for each state-history length.

The measurement behind the default :data:`~dexshare.learn.loop.AGENT_OBS_HORIZON`:

1. collect the operator alone (γ = 0, the SDK's ``collect_episodes`` on the MuJoCo task) into a LeRobot v3.0
   dataset until ``--episodes`` attempts have succeeded (at most ``--max-attempts``, default 3 x that);
2. for every T of ``--obs-horizons``, every noise level of ``--cond-noise`` and every window of
   ``--action-smoothing``, fit a default :class:`~dexshare.agents.DiffusionAgent` conditioned on T states
   (``DiffusionConfig(obs_horizon=T, cond_noise=σ, action_smoothing=w)``) on the successful attempts;
3. evaluate it as a policy (γ = 1 through the diffusion blender, the operator ignored) on the held-out seeds
   (``autonomy_heldout``) and on the seeds of its own first training episodes (``autonomy_train_seeds``: a
   policy that fails there fails in closed loop, not for lack of data coverage), once for every sample count of
   ``--consensus`` (``DiffusionBlender(consensus=n)``: the medoid of n samples per step; the same fitted agent
   and the same seeds for every n).

One JSON line per T, noise level, smoothing window and consensus.
"""

from __future__ import annotations

import itertools
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json, unit_numbers
from dexshare.cli.learn import OPERATOR_CHOICES


def _int_list(
    option: str, text: str, expected: str, ok: Callable[[int], bool], *, skip_empty: bool = False
) -> list[int]:
    """The integers of a comma-separated option value, each passing ``ok``; else a named error with ``expected``."""
    from dexshare.errors import InvalidFieldError

    try:
        values = [int(x) for x in text.split(",") if x.strip() or not skip_empty]
    except ValueError:
        raise InvalidFieldError(option, text, expected) from None
    if not values or not all(ok(v) for v in values):
        raise InvalidFieldError(option, text, expected)
    return values


def _horizons(text: str) -> list[int]:
    expected = "comma-separated integers >= 1, e.g. 1,2,4"
    return _int_list("--obs-horizons", text, expected, lambda v: v >= 1, skip_empty=True)


def _noises(text: str) -> list[float]:
    from dexshare.errors import InvalidFieldError

    expected = "comma-separated numbers in [0, 1], e.g. 0,0.05,0.1"
    return list(unit_numbers(text, lambda _part: InvalidFieldError("--cond-noise", text, expected)))


def _consensus(text: str) -> list[int]:
    return _int_list("--consensus", text, "comma-separated integers >= 1, e.g. 1,8", lambda v: v >= 1)


def _windows(text: str) -> list[int]:
    from dexshare.agents._arrays import is_smoothing_window

    expected = "comma-separated windows: 0 (none) or odd integers >= 1, e.g. 0,5"
    return _int_list("--action-smoothing", text, expected, is_smoothing_window)


@click.command("autonomy")
@click.option("--task", default="gripper_drawer", show_default=True, help="Simulated task (dexshare tasks).")
@click.option("--operator", type=click.Choice(OPERATOR_CHOICES), default="simulated_human", show_default=True)
@click.option("--skill", default="expert", show_default=True, help="Operator skill level.")
@click.option(
    "--episodes", default=20, show_default=True, help="Successful episodes of the operator alone (training data)."
)
@click.option(
    "--max-attempts", default=0, show_default=True, help="Most attempts to reach --episodes successes (0: 3 x it)."
)
@click.option("--obs-horizons", default="1,2,4", show_default=True, help="State-history lengths T to compare.")
@click.option("--eval-episodes", default=20, show_default=True, help="Held-out attempts per T.")
@click.option("--train-steps", default=0, show_default=True, help="Fit steps (0: the agent's default, 10000).")
@click.option(
    "--hidden", default=0, show_default=True, help="Width of the denoiser MLP's hidden layers (0: the default, 256)."
)
@click.option(
    "--cond-noise",
    default="0",
    show_default=True,
    help="Comma-separated training noise levels of the normalised state (DiffusionConfig.cond_noise) to compare.",
)
@click.option(
    "--consensus",
    default="1",
    show_default=True,
    help="Comma-separated samples per step whose medoid is executed (DiffusionBlender consensus) to compare.",
)
@click.option(
    "--action-smoothing",
    default="0",
    show_default=True,
    help="Comma-separated moving-average windows of the training actions (DiffusionConfig.action_smoothing; "
    "0: none) to compare.",
)
@click.option("--seed", default=0, show_default=True)
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Dataset folder (default: temporary).")
@click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON line per T, noise level, smoothing window and consensus."
)
@dexshare_errors
def bench_autonomy(
    task: str,
    operator: str,
    skill: str,
    episodes: int,
    max_attempts: int,
    obs_horizons: str,
    eval_episodes: int,
    train_steps: int,
    hidden: int,
    cond_noise: str,
    consensus: str,
    action_smoothing: str,
    seed: int,
    out: str | None,
    as_json: bool,
) -> None:
    """Autonomy (γ = 1) of the diffusion agent fitted on the operator's demonstrations, per state history."""
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.blend import DiffusionBlender, FixedRatio
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.errors import InvalidFieldError
    from dexshare.learn.collect import collect_demonstrations, collect_episodes, evaluate, valid_training_data
    from dexshare.operators.registry import build_operator
    from dexshare.sim import make
    from dexshare.sim.bounds import action_box

    horizons = _horizons(obs_horizons)
    noises = _noises(cond_noise)
    samples = _consensus(consensus)
    windows = _windows(action_smoothing)
    if hidden < 0:
        raise InvalidFieldError("--hidden", hidden, "0 (the agent's default width) or a width >= 1")
    for option, value in (("--episodes", episodes), ("--eval-episodes", eval_episodes)):
        if value < 1:
            raise InvalidFieldError(option, value, "an integer >= 1")
    if max_attempts < 0 or (max_attempts and max_attempts < episodes):
        raise InvalidFieldError("--max-attempts", max_attempts, f"0 (3 x --episodes) or an integer >= {episodes}")
    if train_steps < 0:
        raise InvalidFieldError("--train-steps", train_steps, "0 (the agent's default) or a number of steps >= 1")
    one_core()
    t = make(task)
    op = build_operator(operator, t, skill=None if operator == "expert" else skill, seed=seed)
    name = operator + ("" if operator == "expert" else f":{skill}")
    with tempfile.TemporaryDirectory(prefix="dexshare-autonomy-") as tmp:
        root = Path(out) if out else Path(tmp) / "dataset"
        attempts = collect_demonstrations(t, op, episodes, root, max_attempts=max_attempts, seed=seed, progress=False)
        ds = DexshareDataset(root)
        s, a, ends, valid = valid_training_data(ds)
        train_seeds = [int(ds.episodes[i].extra["seed"]) for i in valid[:eval_episodes]]
        for T, sigma, window in itertools.product(horizons, noises, windows):
            agent = DiffusionAgent(
                DiffusionConfig(
                    obs_horizon=T,
                    seed=seed,
                    hidden=hidden or DiffusionConfig.hidden,
                    cond_noise=sigma,
                    action_smoothing=window,
                )
            )
            t0 = time.perf_counter()
            res = agent.fit(s, a, ends, steps=train_steps or None, action_bounds=action_box(t))
            train_s = time.perf_counter() - t0
            for n in samples:
                blender = DiffusionBlender(agent, consensus=n)
                held = evaluate(t, op, blender, 1.0, eval_episodes, agent=agent, progress=False)
                own = collect_episodes(
                    t, op, blender, FixedRatio(1.0), len(train_seeds), seeds=train_seeds, progress=False
                )
                row = {
                    "task": task,
                    "operator": name,
                    "obs_horizon": T,
                    "hidden": agent.config.hidden,
                    "cond_noise": sigma,
                    "action_smoothing": window,
                    "consensus": n,
                    "attempts": len(attempts),
                    "valid_episodes": len(valid),
                    "frames": int(s.shape[0]),
                    "train_steps": res.steps,
                    "train_s": round(train_s, 1),
                    "loss_last": round(float(res.loss_last), 4),
                    "autonomy_heldout": held.success_rate,
                    "wilson95_heldout": list(held.wilson95),
                    "outcomes_heldout": list(held.outcomes),
                    "horizon_heldout": held.horizon,
                    "autonomy_train_seeds": sum(r.success for r in own) / len(own) if own else None,
                    "eval_episodes": eval_episodes,
                }
                if as_json:
                    print_json(row)
                else:
                    click.echo(
                        f"{task} T={T} smoothing {window} consensus {n}: "
                        f"autonomy {row['autonomy_heldout']:.2f} held-out, "
                        f"{row['autonomy_train_seeds']} on training seeds ({len(valid)} valid episodes)"
                    )
