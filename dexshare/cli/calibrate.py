"""``dexshare calibrate``: the camera's vision noise and the simulated operator's severity; operator benchmarks.

``calibrate [video] --video ...`` measures the vision noise on a real video; ``calibrate operator`` fits the
simulated operator's failure-mode severity to the unassisted human baseline; ``bench operator`` measures an
operator's unassisted success on seeded episodes.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json

if TYPE_CHECKING:
    from dexshare.operators.calibration import Rollouts


class _CalibrateGroup(click.Group):
    """``calibrate video`` and ``calibrate operator``; ``calibrate --video ...`` (no sub-command) is ``video``."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        """Route arguments that name no sub-command to ``video``."""
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["video", *args]
        return super().parse_args(ctx, args)


@click.group(cls=_CalibrateGroup)
def calibrate() -> None:
    """Calibrations: the camera's vision noise (``video``), the simulated operator's severity (``operator``)."""


@calibrate.command("video")
@click.option(
    "--video",
    required=True,
    type=click.Path(exists=True, dir_okay=False),
    help="A video of a hand (e.g. ../shared/data/human_hand_video.mp4).",
)
@click.option("--model", "model_path", default=None, help="hand_landmarker.task (default: the SDK's lookup).")
@click.option("--window", default=5, show_default=True, help="Savitzky-Golay window [frames] of the jitter measure.")
@click.option("--control-hz", default=20.0, show_default=True, help="Control rate the lag is converted to [Hz].")
@click.option("--max-frames", default=None, type=int, help="Only the first N frames.")
@click.option("--write", "write_path", is_flag=False, flag_value="", default=None, help=(
    "Write the calibration JSON (no value: the committed dexshare/hand/calibration.json)."
))  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def calibrate_video_cmd(
    video: str,
    model_path: str | None,
    window: int,
    control_hz: float,
    max_frames: int | None,
    write_path: str | None,
    as_json: bool,
) -> None:
    """Dropout rate, keypoint jitter, depth error and lag of MediaPipe on VIDEO, as a VisionNoise (one core)."""
    from pathlib import Path

    from dexshare.hand.calibration import CALIBRATION_PATH, calibrate_video

    one_core()
    cal = calibrate_video(video, model_path=model_path, window=window, control_hz=control_hz, max_frames=max_frames)
    data = cal.to_dict()
    if write_path is not None:
        out = Path(write_path) if write_path else CALIBRATION_PATH
        data["command"] = (
            f"dexshare calibrate --video {video} --window {window} --control-hz {control_hz:g} --write"
            + (f" --model {model_path}" if model_path else "")
            + (f" --max-frames {max_frames}" if max_frames is not None else "")
        )
        out.write_text(json.dumps(data, indent=2) + "\n")
        data["written"] = str(out)
    if as_json:
        print_json(data)
        return
    n, m = cal.noise, cal.measured
    click.echo(f"frames {m['frames']}, with a hand {m['detected']} (dropout {n.dropout_prob:.2%})")
    click.echo(f"keypoint jitter {m['jitter_m'] * 1e3:.2f} mm (window {window}); by window {m['jitter_by_window_m']}")
    click.echo(f"wrist translation jitter (x, y, z) {m['wrist_translation_jitter_m']} m")
    click.echo(f"wrist-frame rotation jitter (wrist x, y, z) {m['wrist_rot_jitter_rad']} rad")
    click.echo(
        f"noise model: independent {n.jitter_m * 1e3:.2f} mm, fingers {n.finger_jitter_m * 1e3:.2f} mm, "
        f"rigid rotation {list(n.rigid_rot_rad)} rad, rigid translation {list(n.rigid_pos_m)} m"
    )
    click.echo(f"depth error {n.depth_bias_m * 1e3:.1f} mm (hand size rel. jitter {m['hand_size_rel_jitter']:.4f})")
    click.echo(f"lag {cal.lag_s * 1e3:.1f} ms -> {n.lag_frames} frame(s) at {control_hz:g} Hz")
    if write_path is not None:
        click.echo(f"written to {data['written']}")


@click.command("operators")
@click.option("--episodes", default=20, show_default=True, help="Seeded episodes per task and skill (seeds 0..N-1).")
@click.option("--task", "task_names", multiple=True, help="Task name (repeatable; default: every task).")
@click.option(
    "--skill",
    "skills",
    multiple=True,
    default=("expert", "typical", "novice"),
    show_default=True,
    help="Skill level (repeatable).",
)
@click.option("--noise", default="calibrated", show_default=True, type=click.Choice(["calibrated", "none"]))
@click.option("--fidelity/--no-fidelity", default=True, show_default=True, help=(
    "Also run the scripted expert itself and an 'ideal' operator (no motor error, no vision noise): the "
    "retargeting round trip alone."
))  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_operators(
    episodes: int, task_names: tuple[str, ...], skills: tuple[str, ...], noise: str, fidelity: bool, as_json: bool
) -> None:
    """SimulatedHuman per task and skill: success rate, steps, tracking loss, retarget error, speed (one core).

    ``success`` is over the seeded episodes; ``mean_steps`` the mean control steps until success or the
    horizon; ``success_steps`` the mean steps of the successful episodes; ``clipped_steps`` the fraction of
    steps whose action the task clipped; ``lost_steps`` the fraction flagged ``tracking_lost``;
    ``retarget_error_m`` the mean per-target retargeting error; ``op_ms`` the operator's time per step;
    ``dr_std_rad`` the standard deviation of the operator's rotation delta a_h[3:6] per world axis over all steps.
    """
    import time

    import numpy as np

    from dexshare.operators.human import SimulatedHuman, SkillLevel
    from dexshare.sim import list_tasks, make

    one_core()
    rows = []
    for name in task_names or list_tasks():
        task = make(name)
        runs: list[tuple[str, str | SkillLevel | None]] = [(s, s) for s in skills]
        if fidelity:
            runs = [("scripted_expert", None), ("ideal", SkillLevel("ideal")), *runs]
        for label, skill in runs:
            op = None
            expert = task.make_expert()
            if skill is not None:
                op = SimulatedHuman(task, skill, noise=None if label == "ideal" or noise == "none" else "calibrated")
            wins, steps, win_steps, clipped, lost, errors, op_s = 0, 0, 0, 0, 0, [], 0.0
            drs: list[np.ndarray] = []
            for seed in range(episodes):
                obs, info = task.reset(seed)
                expert.reset()
                if op is not None:
                    op.reset(seed)
                n = 0
                while True:
                    t0 = time.perf_counter()
                    if op is None:
                        a = expert.act(obs, info)
                    else:
                        out = op.act(obs, info)
                        a = out.action
                        drs.append(np.asarray(a[3:6], dtype=float))
                        lost += bool(out.info["tracking_lost"])
                        if out.info.get("retarget_error_m") is not None:
                            errors.append(float(out.info["retarget_error_m"]))
                    op_s += time.perf_counter() - t0
                    obs, _, terminated, truncated, info = task.step(a)
                    n += 1
                    clipped += bool(info["clipped"])
                    if terminated or truncated:
                        break
                success = bool(info["success"])
                wins += success
                steps += n
                win_steps += n if success else 0
            rows.append(
                {
                    "task": name,
                    "operator": label,
                    "noise": None if op is None else ("none" if label == "ideal" else noise),
                    "success": round(wins / max(episodes, 1), 4),
                    "mean_steps": round(steps / max(episodes, 1), 1),
                    "success_steps": round(win_steps / wins, 1) if wins else None,
                    "horizon": task.horizon,
                    "clipped_steps": round(clipped / max(steps, 1), 4),
                    "lost_steps": round(lost / max(steps, 1), 4),
                    "retarget_error_m": round(float(np.mean(errors)), 5) if errors else None,
                    "op_ms": round(op_s / max(steps, 1) * 1e3, 3),
                    "dr_std_rad": [round(float(v), 5) for v in np.std(drs, axis=0)] if drs else None,
                }
            )
        task.close()
    if as_json:
        print_json({"episodes": episodes, "noise": noise, "rows": rows})
        return
    for r in rows:
        click.echo(
            f"{r['task']:20s} {r['operator']:16s} success {r['success']:6.1%}  steps {r['mean_steps']:6.1f}/"
            f"{r['horizon']}  clipped {r['clipped_steps']:.1%}  lost {r['lost_steps']:.1%}  {r['op_ms']:.2f} ms/step"
        )


def _rollouts_row(task: str, label: str, r: Rollouts) -> dict[str, object]:
    return {"task": task, "operator": label, **r.to_dict()}


@calibrate.command("operator")
@click.option("--task", "task_names", multiple=True, help="Task name (repeatable; default: every task).")
@click.option("--target", default=None, type=float, help=(
    "Target unassisted success in [0, 1] (one task only; default: the measured human baseline of the task)."
))  # fmt: skip
@click.option("--episodes", default=30, show_default=True, help="Calibration episodes per evaluated severity.")
@click.option("--max-evals", default=7, show_default=True, help="Most severities evaluated per task (ends included).")
@click.option("--min-severity", default=0.0, show_default=True, help="Low end of the severity range searched.")
@click.option("--max-severity", default=4.0, show_default=True, help="High end of the severity range searched.")
@click.option("--write", "write_path", is_flag=False, flag_value="", default=None, help=(
    "Write the fitted tasks into the calibration JSON once all are fitted (no value: the committed "
    "dexshare/operators/operator_calibration.json)."
))  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def calibrate_operator(
    task_names: tuple[str, ...],
    target: float | None,
    episodes: int,
    max_evals: int,
    min_severity: float,
    max_severity: float,
    write_path: str | None,
    as_json: bool,
) -> None:
    """Fit the ``typical`` operator's severity per task, without assistance, to the unassisted human success.

    The SimulatedHuman (vision noise calibrated from the video) runs alone, through IdentityBlender at γ = 0,
    on the calibration seeds 2,000,000 + i; one severity per task scales every failure mode. Nothing is written
    unless every asked task was fitted.
    """
    import sys
    from pathlib import Path

    from dexshare.errors import InvalidFieldError
    from dexshare.operators.calibration import TARGET_SUCCESS, check_target, fit_severity, write_calibration
    from dexshare.sim import list_tasks

    one_core()
    names = list(task_names) or list_tasks()
    for name in names:
        if name not in list_tasks():
            from dexshare.errors import UnknownChoiceError

            raise UnknownChoiceError("task", name, list_tasks())
    if target is not None and len(names) != 1:
        raise InvalidFieldError("--target", target, "one --task with it (each task has its own baseline)")
    targets = {n: check_target(n, TARGET_SUCCESS.get(n, 0.5) if target is None else target) for n in names}

    def progress(s: float, r: Rollouts) -> None:
        sys.stderr.write(f"  severity {s:.3f}: {_rollouts_row('', '', r)['success']}\n")

    fits = []
    for name in names:
        sys.stderr.write(f"{name}: target {targets[name]}\n")
        fits.append(
            fit_severity(
                name,
                targets[name],
                episodes=episodes,
                max_evals=max_evals,
                severity_range=(min_severity, max_severity),
                progress=progress,
            )
        )
    data: dict[str, object] = {"episodes": episodes, "fits": [f.to_dict() for f in fits]}
    if write_path is not None:
        command = "dexshare calibrate operator " + " ".join(f"--task {n}" for n in names)
        command += f" --episodes {episodes} --max-evals {max_evals}"
        command += f" --min-severity {min_severity:g} --max-severity {max_severity:g}"
        command += f" --target {target:g}" if target is not None else ""
        out = write_calibration(fits, Path(write_path) if write_path else None, command=command + " --write")
        data["written"] = str(out)
    if as_json:
        print_json(data)
        return
    for f in fits:
        r = f.result
        click.echo(
            f"{f.task:20s} target {f.target:.2f}  severity {f.severity:.3f}  success {r.success:.3f} "
            f"[{r.wilson95[0]:.2f}, {r.wilson95[1]:.2f}]  steps {r.mean_steps:.1f}/{r.horizon}"
        )


@click.command("operator")
@click.option("--task", "task_names", multiple=True, help="Task name (repeatable; default: every task).")
@click.option("--skill", default="typical", show_default=True, help="SimulatedHuman skill level.")
@click.option("--pilot", default=None, help=(
    "Instead of the SimulatedHuman: a literature pilot over the scripted expert, noisy:<ε> or laggy:<p>."
))  # fmt: skip
@click.option("--expert", "scripted", is_flag=True, help="Instead: the task's scripted expert itself.")
@click.option("--episodes", default=30, show_default=True, help="Seeded episodes per task.")
@click.option("--seed", "first_seed", default=1_000_000, show_default=True, help=(
    "First task seed (default: the evaluation seeds, disjoint from the calibration's 2,000,000 + i)."
))  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_operator(
    task_names: tuple[str, ...],
    skill: str,
    pilot: str | None,
    scripted: bool,
    episodes: int,
    first_seed: int,
    as_json: bool,
) -> None:
    """One operator alone (IdentityBlender, γ = 0) per task: success with its Wilson 95 % interval, steps."""
    from dexshare.errors import InvalidFieldError, UnknownChoiceError
    from dexshare.operators.calibration import TARGET_SUCCESS, make_pilot, run_unassisted
    from dexshare.operators.expert import ExpertOperator
    from dexshare.operators.human import SKILL_LEVELS, SimulatedHuman
    from dexshare.sim import list_tasks, make

    one_core()
    if pilot is not None and scripted:
        raise InvalidFieldError("--pilot", pilot, "either --pilot or --expert, not both")
    if pilot is None and not scripted and skill not in SKILL_LEVELS:
        raise UnknownChoiceError("skill level", skill, SKILL_LEVELS)
    if isinstance(episodes, bool) or episodes < 1:
        raise InvalidFieldError("--episodes", episodes, "an integer >= 1")
    names = list(task_names) or list_tasks()
    for name in names:
        if name not in list_tasks():
            raise UnknownChoiceError("task", name, list_tasks())
    label = f"pilot {pilot}" if pilot else ("expert" if scripted else f"simulated_human {skill}")
    rows = []
    seeds = [first_seed + i for i in range(episodes)]
    for name in names:
        task = make(name)
        if pilot is not None:
            op = make_pilot(pilot, task, seed=0)
        elif scripted:
            op = ExpertOperator(task)
        else:
            op = SimulatedHuman(task, skill, seed=0)
        row = _rollouts_row(name, label, run_unassisted(task, op, seeds))
        row["target"] = TARGET_SUCCESS.get(name)
        rows.append(row)
        task.close()
    if as_json:
        print_json({"episodes": episodes, "operator": label, "rows": rows})
        return
    for r in rows:
        ci = list(r["wilson95"])  # type: ignore[call-overload]
        click.echo(
            f"{r['task']:20s} {label:24s} success {r['success']:.3f} [{ci[0]:.2f}, {ci[1]:.2f}] "
            f"(target {r['target']})  "
            f"steps {r['mean_steps']}/{r['horizon']}"
        )
