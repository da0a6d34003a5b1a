"""``dexshare demo``: the README's main job, end to end with what the SDK has."""

from __future__ import annotations

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, print_json


@click.command()
@click.option("--frames", default=30, show_default=True, help="Frames of the synthetic hand motion.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def demo(frames: int, as_json: bool) -> None:
    """List the robots, then drive the human hand model from open to a power grasp and check its kinematics.

    Each frame's 21 keypoints come from the human_hand URDF's forward kinematics (pinocchio) and are checked
    against an independent implementation (yourdfpy).
    """
    from dexshare.robot import list_robots, load_robot

    robots = []
    for name in list_robots():
        robot = load_robot(name)
        robots.append({"name": name, "kind": robot.kind, "side": robot.side, "dof": robot.nq})
    hand = load_robot("human_hand")
    frames_kp = list(hand.config.keypoints)
    q_open = hand.neutral()
    q_fist = np.clip(np.where(hand.upper > 1.0, 0.8 * hand.upper, 0.0), hand.lower, hand.upper)
    spans, worst = [], 0.0
    for t in np.linspace(0.0, 1.0, frames):
        q = (1 - t) * q_open + t * q_fist
        kp = hand.frame_positions(q, frames_kp)
        ref = hand.fk_yourdfpy(q, frames_kp)
        worst = max(worst, max(float(np.abs(ref[f][:3, 3] - kp[i]).max()) for i, f in enumerate(frames_kp)))
        spans.append(float(np.linalg.norm(kp[[4, 8, 12, 16, 20]], axis=1).mean()))
    motion = {
        "frames": frames,
        "mean_tip_distance_open_mm": round(spans[0] * 1e3, 1),
        "mean_tip_distance_grasp_mm": round(spans[-1] * 1e3, 1),
        "max_fk_disagreement_m": worst,
    }
    if as_json:
        print_json({"robots": robots, "human_hand_motion": motion})
        return
    click.echo("Robots:")
    for r in robots:
        click.echo(f"  {r['name']:16s} {r['kind']:8s} {r['side']:6s} dof={r['dof']}")
    m = motion
    click.echo(
        f"Human hand, open -> power grasp over {frames} frames: mean wrist-to-fingertip distance "
        f"{m['mean_tip_distance_open_mm']} mm -> {m['mean_tip_distance_grasp_mm']} mm; "
        f"pinocchio vs yourdfpy keypoints agree to {m['max_fk_disagreement_m']:.1e} m."
    )
