"""``dexshare calibrate``: measure the vision noise of the SDK's MediaPipe estimator on a real video."""

from __future__ import annotations

import json

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json


@click.command()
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
    "Write the calibration JSON (no value: the committed dexshare/learn/calibration.json)."
))  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def calibrate(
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
    default=("expert", "novice"),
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
