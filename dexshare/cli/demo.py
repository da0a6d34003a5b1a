"""``dexshare demo``: the quick start's main job, the joint-learning loop end to end on one task.

operator (a simulated human: the expert's intent -> synthetic hand -> vision noise -> the SDK's retargeter) ->
blend (the diffusion assistant) -> MuJoCo task -> LeRobot dataset -> fine-tune -> evaluation, with progress bars;
it prints a table assisted vs unassisted and writes a run folder with the dataset, the agent checkpoint and
``report.html``. ``dexshare demo --retarget-only`` runs the retargeting demo (the synthetic hand open -> pinch ->
power retargeted onto every hand and gripper, with its checks), :func:`retarget_motion`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, print_json
from dexshare.cli.learn import OPERATOR_CHOICES, loop_options
from dexshare.learn.collect import ASSIST_CONSENSUS, DEFAULT_ASSIST

# The default demo: chosen so that the whole run takes <= 5 minutes on 2 cores (README "Quick start").
DEMO_TASK = "gripper_drawer"
DEMO_OPERATOR = "simulated_human"
DEMO_SKILL = "typical"
# Its assistance is the shipped default of the loop (DEFAULT_ASSIST, ASSIST_CONSENSUS), after 20 expert
# demonstrations as the loop's prior.
DEMO_PRIOR_EPISODES = 20
DEMO_GAMMA = DEFAULT_ASSIST
DEMO_CONSENSUS = ASSIST_CONSENSUS


def retarget_motion(robot_name: str, frames: int, method: str | None = None) -> dict[str, Any]:
    """Retarget the synthetic hand going open -> pinch -> power onto ``robot_name``; the checks of the demo."""
    from dexshare.hand.synthetic import SyntheticHand, pose_motion, wrist_pose
    from dexshare.retarget import load_retargeter

    rt = load_retargeter(robot_name, method)
    robot = rt.robot
    hand = SyntheticHand(side=rt.side)
    per_segment = max(1, frames // 2)
    qs = pose_motion(["open", "pinch", "power"], per_segment)
    marks = {"open": 0, "pinch": per_segment, "power": 2 * per_segment}
    tip_frames = set(robot.config.fingertips.values())
    tip_errors: list[float] = []
    violations = 0
    closing: dict[str, float] = {}
    for i, q_human in enumerate(qs):
        T = wrist_pose([0.0, 0.0, 0.5 + 0.002 * i], [0.0, 0.0, 0.01 * i])  # the wrist drifts: a non-zero delta
        res = rt.retarget(hand.clean_keypoints(q_human, T, timestamp=i / 30.0))
        violations += int(not robot.within_limits(res.q, tol=0.0))
        if robot.kind == "hand":
            tips = [
                k
                for k, name in enumerate(res.targets)
                if any(name == f or name.startswith(f + "-") for f in tip_frames)
            ]
            tip_errors += [float(res.error[k]) for k in tips]
            p = rt.fingertip_positions(res.q)  # type: ignore[attr-defined]
            value = float(np.linalg.norm(p[0] - p[1]))  # thumb - index
        else:
            tip_errors.append(float(res.error[0]))  # the width error
            value = float(res.action[-1])
        for name, k in marks.items():
            if i == k:
                closing[name] = round(value * 1e3, 1)
    return {
        "robot": robot_name,
        "kind": robot.kind,
        "method": rt.method,
        "frames": len(qs),
        "tip_error_mean_mm": round(float(np.mean(tip_errors)) * 1e3, 2),
        "tip_error_max_mm": round(float(np.max(tip_errors)) * 1e3, 2),
        "joint_limit_violations": violations,
        ("thumb_index_mm" if robot.kind == "hand" else "width_mm"): closing,
    }


def retarget_demo(frames: int, as_json: bool) -> None:
    """List the robots, then retarget a synthetic hand (open -> pinch -> power) onto every hand and gripper.

    Hands with the vector and the DexPilot method (whose pinch projection closes the thumb on the index).
    For each robot: the fingertip error (hands: robot fingertip vectors vs the scaled human ones; grippers: the
    width error), joint-limit violations (must be 0), and how the thumb-index distance (hands) or the gripper
    width follows the human hand closing.
    """
    from dexshare.robot import list_robots, load_robot

    robots = []
    results: list[dict[str, Any]] = []
    from dexshare.errors import HandPackageNotFoundError

    for name in list_robots():
        try:
            robot = load_robot(name)
        except HandPackageNotFoundError as exc:  # a hand of the [hands] extra that is not installed
            robots.append({"name": name, "kind": "hand", "side": "", "dof": 0, "missing": str(exc)})
            continue
        robots.append({"name": name, "kind": robot.kind, "side": robot.side, "dof": robot.nq})
        if robot.kind == "hand":
            results += [retarget_motion(name, frames, m) for m in ("vector", "dexpilot")]
        elif robot.kind == "gripper":
            results.append(retarget_motion(name, frames))
    if as_json:
        print_json({"robots": robots, "retargeting": results})
        return
    click.echo("Robots:")
    for row in robots:
        click.echo(f"  {row['name']:16s} {row['kind']:8s} {row['side']:6s} dof={row['dof']}")
    click.echo("Synthetic hand open -> pinch -> power, retargeted:")
    for r in results:
        key = "thumb_index_mm" if r["kind"] == "hand" else "width_mm"
        closing = " -> ".join(f"{k} {v} mm" for k, v in r[key].items())
        click.echo(
            f"  {r['robot']:16s} {r['method']:8s} tip error mean {r['tip_error_mean_mm']} mm "
            f"(max {r['tip_error_max_mm']}), joint-limit violations {r['joint_limit_violations']}; "
            f"{key.replace('_mm', '')}: {closing}"
        )


def _figures(stats: Any) -> dict[str, Any]:
    return {
        "success_rate": stats.success_rate,
        "wilson95": list(stats.wilson95),
        "horizon": stats.horizon,
        "collection_speed": stats.collection_speed,
    }


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def _defaulted(name: str) -> bool:
    """Whether the current command's parameter ``name`` took its default (was not given)."""
    return click.get_current_context().get_parameter_source(name) is click.core.ParameterSource.DEFAULT


def _with_prior(cfg: Any, n: int, skill: str, root: Path, *, progress: bool) -> Any:
    """``cfg`` with ``n`` successful attempts of its operator at ``skill`` (collected into ``root``) as its prior."""
    from dataclasses import replace

    from dexshare.errors import InvalidFieldError
    from dexshare.learn.collect import collect_prior

    if cfg.prior is not None:
        raise InvalidFieldError("--prior", cfg.prior, "no --prior with --prior-episodes (the demo collects them)")
    if n < 0:
        raise InvalidFieldError("--prior-episodes", n, "an integer >= 0")
    replace(cfg, skill=skill)  # the prior's skill is valid before any work
    collect_prior(cfg.task, cfg.operator, skill, n, root, seed=cfg.seed, progress=progress)
    return replace(cfg, prior=str(root))


@click.command()
@click.option("--task", default=DEMO_TASK, show_default=True, help="Simulated task (dexshare tasks).")
@click.option("--operator", type=click.Choice(OPERATOR_CHOICES), default=DEMO_OPERATOR, show_default=True)
@click.option(
    "--skill",
    default=None,
    help=f"Operator skill level (simulated_human: expert, typical, novice; default {DEMO_SKILL}; noisy_expert: "
    "expert, novice; default novice).",
)
@loop_options(gamma=DEMO_GAMMA, consensus=DEMO_CONSENSUS, prior_episodes=DEMO_PRIOR_EPISODES)
@click.option("--quick", is_flag=True, help="Tiny sizes (a smoke run in well under a minute; figures meaningless).")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Run folder (default runs/demo-<time>).")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as one JSON line.")
@click.option("--quiet", is_flag=True, help="No progress bars or log lines on stderr.")
@click.option("--retarget-only", is_flag=True, help="Only the retargeting demo (synthetic hand onto every robot).")
@click.option("--frames", default=30, show_default=True, help="Frames of the --retarget-only hand motion.")
@dexshare_errors
def demo(
    task: str,
    operator: str,
    skill: str | None,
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
    prior_episodes: int,
    prior_skill: str,
    seed: int,
    quick: bool,
    out: str | None,
    as_json: bool,
    quiet: bool,
    retarget_only: bool,
    frames: int,
) -> None:
    """Joint learning end to end: a simulated operator collects with a diffusion assistant that learns round by round.

    First PRIOR_EPISODES successful attempts of the operator at PRIOR_SKILL alone (OUT/prior), the loop's prior
    (0: none). Round 0: the operator alone (gamma 0); the agent is trained on the prior and the valid episodes.
    Next rounds: the agent shares control at GAMMA (the medoid of CONSENSUS blends per step) and is fine-tuned on
    all of them. Then the operator is evaluated on the same held-out seeds alone (unassisted, gamma 0) and with
    the final agent (assisted, and at every gamma of 0, 0.25, 0.5, 0.75, 1). Prints the comparison, writes
    OUT/dataset (LeRobot v3.0), OUT/agent (checkpoint), OUT/report.html and OUT/result.json.
    """
    if retarget_only:
        retarget_demo(frames, as_json)
        return
    if skill is None:
        skill = DEMO_SKILL if operator == "simulated_human" else "novice"
    from dexshare.cli.learn import parse_gamma, single_core
    from dexshare.experiments.report import (
        COMPARISON_HEADER,
        ROUND_HEADER,
        comparison_rows,
        joint_learning_figures,
        round_rows,
        write_report,
    )
    from dexshare.learn.loop import JointLearning, JointLearningConfig
    from dexshare.stats import paired_difference

    single_core()
    t0 = time.perf_counter()
    g = parse_gamma(gamma, allow_zero=False)
    if quick:
        rounds, episodes, eval_episodes = min(rounds, 2), min(episodes, 3), min(eval_episodes, 3)
        prior_episodes = min(prior_episodes, 2)
        train_steps, finetune_steps = train_steps or 200, finetune_steps or 50
    sweep: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
    if not isinstance(g, str) and g not in sweep:
        sweep = (*sweep, g)
    cfg = JointLearningConfig(
        task=task,
        operator=operator,
        skill=skill,
        rounds=rounds,
        episodes=episodes,
        gamma=g,
        train_steps=train_steps,
        finetune_steps=finetune_steps,
        retrain=retrain,
        agent_hidden=agent_hidden,
        consensus=consensus,
        action_smoothing=action_smoothing,
        idle_window=idle_window,
        prior=prior,
        eval_gammas=sweep,
        eval_episodes=eval_episodes,
        eval_every_round=False,
        eval_seed_set=seed_set,
        seed=seed,
    )
    folder = Path(out) if out else Path("runs") / f"demo-{time.strftime('%Y%m%d-%H%M%S')}"
    log = None if quiet else (lambda line: click.echo(line, err=True))
    if prior is not None and _defaulted("prior_episodes"):
        prior_episodes = 0  # a dataset given replaces the demo's own prior demonstrations
    if prior_episodes:
        cfg = _with_prior(cfg, prior_episodes, prior_skill, folder / "prior", progress=not quiet)
    jl = JointLearning(cfg, folder, progress=not quiet, log=log)
    res = jl.run()
    last = res.rounds[-1].eval
    un = last[0.0]
    assisted = last.get(g)
    notes = [n for r in res.rounds for n in r.notes]
    if assisted is None:
        notes.append("no agent was trained (no successful episode): the assisted figures are the unassisted ones")
        assisted = un
    data: dict[str, Any] = {
        "task": task,
        "operator": f"{operator}:{skill}",
        "gamma": g,
        "assisted": _figures(assisted),
        "unassisted": _figures(un),
        "ratios": {
            "success_gain": assisted.success_rate - un.success_rate,
            "horizon": _ratio(assisted.horizon, un.horizon),
            "collection_speed": _ratio(assisted.collection_speed, un.collection_speed),
        },
        "paired": {
            "vs_unassisted": paired_difference(assisted.outcomes, un.outcomes),
            **({"vs_agent_alone": paired_difference(assisted.outcomes, last[1.0].outcomes)} if 1.0 in last else {}),
        },
        "autonomy": _figures(last[1.0]) if 1.0 in last else None,
        "success_vs_gamma": {str(k): v.success_rate for k, v in last.items()},
        "rounds": [
            {
                "round": r.round,
                "gamma": r.gamma,
                "assisted": r.assisted,
                **_figures(r.collection),
                "valid_episodes": r.valid_episodes,
            }
            for r in res.rounds
        ],
        "eval_episodes": eval_episodes,
        "prior": cfg.prior,
        "reset_time_s": cfg.reset_time_s,
        "notes": notes,
        "out": str(folder),
        "dataset": res.dataset,
        "checkpoint": res.checkpoint,
        "report": str(folder / "report.html"),
    }
    title = f"dexshare demo: {task}, {operator}:{skill}, γ = {g}"
    write_report(
        folder / "report.html",
        title,
        intro=(
            f"{rounds} rounds of {episodes} attempts (round 0 at γ = 0), then {eval_episodes} held-out attempts "
            f"per γ with the final agent. Collection speed: successful episodes per hour of operator time "
            f"(steps at {jl.task.spec.control_hz:g} Hz + {cfg.reset_time_s:g} s reset per attempt)."
        ),
        tables=[
            (
                f"Assisted (γ = {g}) vs unassisted, same operator, same held-out seeds",
                COMPARISON_HEADER,
                comparison_rows(assisted, un),
            ),
            ("Rounds of collection", ROUND_HEADER, round_rows(res.rounds)),
        ],
        figures=joint_learning_figures(res.rounds),
        details=json.dumps(res.to_dict(), indent=1, default=float),
    )
    data["wall_s"] = time.perf_counter() - t0
    (folder / "result.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    if as_json:
        print_json(data)
        return
    click.echo(f"\n{title}  (held-out seeds: {eval_episodes} attempts each)")
    click.echo(f"{'':26s}{'unassisted':>12s}{'assisted':>12s}")
    for label, key, fmt in (
        ("success rate", "success_rate", "{:.0%}"),
        ("horizon [steps]", "horizon", "{:.1f}"),
        ("collection speed [ep/h]", "collection_speed", "{:.1f}"),
    ):
        u, a = data["unassisted"][key], data["assisted"][key]
        click.echo(f"{label:26s}{'-' if u is None else fmt.format(u):>12s}{'-' if a is None else fmt.format(a):>12s}")
    click.echo("success vs gamma: " + ", ".join(f"{k}: {v:.0%}" for k, v in data["success_vs_gamma"].items()))
    click.echo(
        "rounds: " + ", ".join(f"{r['round']}: {r['success_rate']:.0%} (γ={r['gamma']})" for r in data["rounds"])
    )
    for n in notes:
        click.echo(f"note: {n}")
    click.echo(f"run folder: {folder} (dataset/, agent/, report.html)  [{data['wall_s']:.0f} s]")
