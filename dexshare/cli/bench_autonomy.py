"""``dexshare bench autonomy``: how well the loop's diffusion agent acts alone, learned from whose demonstrations.

The measurement behind the agent's defaults (:data:`~dexshare.learn.loop.AGENT_OBS_HORIZON`, ``idle_window``):

1. for every demonstration source of ``--sources`` (default: ``--operator`` at ``--skill``), collect it alone
   (γ = 0, the SDK's ``collect_episodes`` on the MuJoCo task) into a LeRobot v3.0 dataset until
   ``--episodes`` attempts have succeeded (at most ``--max-attempts``, default 3 x that), and
   ``--holdout-episodes`` more on other seeds (never trained on); the sources:

   - ``scripted``: the task's scripted expert, its actions executed as they are;
   - ``human``: the :class:`~dexshare.operators.human.SimulatedHuman` at ``--skill`` behind the calibrated
     camera noise (the teleoperation path: hand -> camera -> canonical frame -> retargeting);
   - ``human-clean``: the same without the camera's noise;
   - ``human-perfect``: without the noise, the failure modes and the reaction time (the expert's own decisions,
     performed through the teleoperation path);

2. for every T of ``--obs-horizons``, noise level of ``--cond-noise``, window of ``--action-smoothing`` and
   pause window of ``--idle-window``, fit a default :class:`~dexshare.agents.DiffusionAgent`
   (``DiffusionConfig(obs_horizon=T, cond_noise=σ, action_smoothing=w, idle_window=p)``) on the successes;
3. evaluate it as a policy (γ = 1 through the diffusion blender, the operator ignored) on the held-out seeds
   (``autonomy_heldout``) and on the seeds of its own first training episodes (``autonomy_train_seeds``: a
   policy that fails there fails in closed loop, not for lack of data coverage), once for every sample count of
   ``--consensus`` (``DiffusionBlender(consensus=n)``: the medoid of n samples per step).

Each JSON line (per source, T, noise level, smoothing window, pause window and consensus) also carries the
diagnosis (:mod:`dexshare.experiments.diagnose`): ``demonstrations`` (frames, steps, near-zero moves, pause
frames, phase shares), ``failures`` (held-out outcomes: success / timeout / left the task, the phase each
failure ended and stalled in) and ``action_error_holdout`` (the agent's action error on the held-out
demonstrations' frames).
"""

from __future__ import annotations

import itertools
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json, unit_numbers
from dexshare.cli.learn import OPERATOR_CHOICES
from dexshare.learn.loop import AGENT_IDLE_WINDOW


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


SOURCES = ("scripted", "human", "human-clean", "human-perfect")
"""The demonstration sources of ``--sources`` (see the module docstring)."""


def _sources(text: str) -> list[str]:
    from dexshare.errors import UnknownChoiceError

    names = [x.strip() for x in text.split(",")]
    for name in names:
        if name not in SOURCES:
            raise UnknownChoiceError("--sources entry", name, SOURCES)
    return names


def _idle_windows(text: str) -> list[int]:
    from dexshare.agents._arrays import is_idle_window

    expected = "comma-separated pause windows: 0 (keep every frame) or integers >= 2, e.g. 0,10"
    return _int_list("--idle-window", text, expected, is_idle_window)


def _source_operator(source: str, task: Any, skill: str, seed: int) -> tuple[Any, str]:
    """The operator of a demonstration source and its name in the JSON rows."""
    from dexshare.operators.human import SimulatedHuman
    from dexshare.operators.registry import build_operator
    from dexshare.operators.skill import PERFECT

    if source == "scripted":
        return build_operator("expert", task, seed=seed), "expert"
    if source == "human-perfect":
        return SimulatedHuman(task, PERFECT, noise=None, seed=seed), "simulated_human:perfect:no_noise"
    noise = "calibrated" if source == "human" else None
    name = f"simulated_human:{skill}" + ("" if noise else ":no_noise")
    return SimulatedHuman(task, skill, noise=noise, seed=seed), name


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
@click.option(
    "--idle-window",
    default=str(AGENT_IDLE_WINDOW),
    show_default=True,
    help="Comma-separated pause windows of the training frames (DiffusionConfig.idle_window; 0: keep every frame) "
    "to compare.",
)
@click.option(
    "--sources",
    default=None,
    help="Comma-separated demonstration sources (" + ", ".join(SOURCES) + "); default: --operator at --skill.",
)
@click.option(
    "--holdout-episodes",
    default=2,
    show_default=True,
    help="Successful demonstrations on other seeds, never trained on, for the action error (0: none).",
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
    idle_window: str,
    sources: str | None,
    holdout_episodes: int,
    seed: int,
    out: str | None,
    as_json: bool,
) -> None:
    """Autonomy (γ = 1) of the diffusion agent fitted on demonstrations, per source, history and training filter."""
    from dexshare.errors import InvalidFieldError

    horizons = _horizons(obs_horizons)
    noises = _noises(cond_noise)
    samples = _consensus(consensus)
    windows = _windows(action_smoothing)
    pauses = _idle_windows(idle_window)
    names = _sources(sources) if sources is not None else None
    if hidden < 0:
        raise InvalidFieldError("--hidden", hidden, "0 (the agent's default width) or a width >= 1")
    for option, value in (("--episodes", episodes), ("--eval-episodes", eval_episodes)):
        if value < 1:
            raise InvalidFieldError(option, value, "an integer >= 1")
    if holdout_episodes < 0:
        raise InvalidFieldError("--holdout-episodes", holdout_episodes, "an integer >= 0 (0: no action error)")
    if max_attempts < 0 or (max_attempts and max_attempts < episodes):
        raise InvalidFieldError("--max-attempts", max_attempts, f"0 (3 x --episodes) or an integer >= {episodes}")
    if train_steps < 0:
        raise InvalidFieldError("--train-steps", train_steps, "0 (the agent's default) or a number of steps >= 1")
    from dexshare.operators.human import resolve_skill
    from dexshare.sim import make

    one_core()
    t = make(task)
    if operator == "simulated_human" or names:
        resolve_skill(skill, t.spec.name)  # an unknown skill is refused before any work
    if names is None:
        from dexshare.operators.registry import build_operator

        op = build_operator(operator, t, skill=None if operator == "expert" else skill, seed=seed)
        runs = [(op, operator + ("" if operator == "expert" else f":{skill}"))]
    else:
        runs = [_source_operator(name, t, skill, seed) for name in names]
    for op, name in runs:
        grid: dict[str, list[Any]] = {
            "horizons": list(horizons),
            "noises": list(noises),
            "windows": list(windows),
            "pauses": list(pauses),
            "samples": list(samples),
        }
        _bench_source(t, op, name, episodes, max_attempts, holdout_episodes, eval_episodes, train_steps, hidden,
                      grid, seed, out, as_json)  # fmt: skip


def _bench_source(
    t: Any,
    op: Any,
    name: str,
    episodes: int,
    max_attempts: int,
    holdout_episodes: int,
    eval_episodes: int,
    train_steps: int,
    hidden: int,
    grid: dict[str, list[Any]],
    seed: int,
    out: str | None,
    as_json: bool,
) -> None:
    """Collect one source's demonstrations, then fit and evaluate one agent per setting of ``grid``."""
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.blend import DiffusionBlender, FixedRatio
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.experiments.diagnose import action_error, demonstration_stats, failure_table
    from dexshare.learn.collect import (
        EVAL_SEED_OFFSET,
        collect_demonstrations,
        collect_episodes,
        task_writer,
        valid_training_data,
    )
    from dexshare.learn.metrics import summarize
    from dexshare.sim.bounds import action_box

    with tempfile.TemporaryDirectory(prefix="dexshare-autonomy-") as tmp:
        root = Path(out) / name.replace(":", "-") if out else Path(tmp) / "dataset"
        attempts = collect_demonstrations(t, op, episodes, root, max_attempts=max_attempts, seed=seed, progress=False)
        ds = DexshareDataset(root)
        s, a, ends, valid = valid_training_data(ds)
        train_seeds = [int(ds.episodes[i].extra["seed"]) for i in valid[:eval_episodes]]
        demos = demonstration_stats(t, s, a, ends)
        holdout = None
        if holdout_episodes:
            hold_root = Path(tmp) / "holdout"
            collect_demonstrations(t, op, holdout_episodes, hold_root, seed=seed + HOLDOUT_SEED_OFFSET, progress=False)
            hs, ha, hends, _ = valid_training_data(DexshareDataset(hold_root))
            holdout = (hs, ha, hends)
        for T, sigma, window, pause in itertools.product(
            grid["horizons"], grid["noises"], grid["windows"], grid["pauses"]
        ):
            agent = DiffusionAgent(
                DiffusionConfig(
                    obs_horizon=T,
                    seed=seed,
                    hidden=hidden or DiffusionConfig.hidden,
                    cond_noise=sigma,
                    action_smoothing=window,
                    idle_window=pause,
                )
            )
            t0 = time.perf_counter()
            res = agent.fit(s, a, ends, steps=train_steps or None, action_bounds=action_box(t))
            train_s = time.perf_counter() - t0
            err = None if holdout is None else action_error(agent, *holdout, seed=seed)
            for n in grid["samples"]:
                blender = DiffusionBlender(agent, consensus=n)
                eval_root = Path(tmp) / f"eval-{T}-{sigma}-{window}-{pause}-{n}"
                seeds = [EVAL_SEED_OFFSET + i for i in range(eval_episodes)]
                with task_writer(t, eval_root) as writer:
                    recs = collect_episodes(
                        t, op, blender, FixedRatio(1.0), eval_episodes, seeds=seeds, writer=writer, progress=False
                    )
                evald = DexshareDataset(eval_root)
                traces = [
                    (
                        evald.episode(r.dataset_index, ["observation.state"])["observation.state"],
                        r.success,
                        bool(evald.episodes[r.dataset_index].extra.get("left_the_task", False)),
                    )
                    for r in recs
                    if r.dataset_index is not None
                ]
                held = summarize(recs, t.spec.control_hz)
                own = collect_episodes(
                    t, op, blender, FixedRatio(1.0), len(train_seeds), seeds=train_seeds, progress=False
                )
                row = {
                    "task": t.spec.name,
                    "operator": name,
                    "obs_horizon": T,
                    "hidden": agent.config.hidden,
                    "cond_noise": sigma,
                    "action_smoothing": window,
                    "idle_window": pause,
                    "consensus": n,
                    "attempts": len(attempts),
                    "valid_episodes": len(valid),
                    "frames": int(s.shape[0]),
                    "train_steps": res.steps,
                    "train_s": round(train_s, 1),
                    "loss_last": round(float(res.loss_last), 4),
                    "idle_frames_dropped": round(float(res.info.get("idle_frames_dropped", 0.0)), 3),
                    "autonomy_heldout": held.success_rate,
                    "wilson95_heldout": list(held.wilson95),
                    "outcomes_heldout": list(held.outcomes),
                    "horizon_heldout": held.horizon,
                    "autonomy_train_seeds": sum(r.success for r in own) / len(own) if own else None,
                    "eval_episodes": eval_episodes,
                    "demonstrations": demos,
                    "failures": failure_table(t, traces),
                    "action_error_holdout": err,
                }
                if as_json:
                    print_json(row)
                else:
                    click.echo(
                        f"{t.spec.name} {name} T={T} smoothing {window} pauses {pause} consensus {n}: "
                        f"autonomy {row['autonomy_heldout']:.2f} held-out, "
                        f"{row['autonomy_train_seeds']} on training seeds ({len(valid)} valid episodes); "
                        f"failures {row['failures']['outcomes']}, stalled in {row['failures']['stalled_in']}"
                    )


HOLDOUT_SEED_OFFSET = 5_000_000
"""The held-out demonstrations of ``--holdout-episodes`` use seeds from ``seed + HOLDOUT_SEED_OFFSET`` on: disjoint
from the training demonstrations, the evaluation seeds (:data:`~dexshare.learn.collect.EVAL_SEED_OFFSET`), the
calibration seeds and the prior's (:data:`~dexshare.learn.collect.PRIOR_SEED_OFFSET`)."""
