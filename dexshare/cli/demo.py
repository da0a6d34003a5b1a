"""``dexshare demo``: the README's main job, end to end with what the SDK has (for now: hand -> robot retargeting)."""

from __future__ import annotations

from typing import Any

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, print_json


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
            tips = [k for k, name in enumerate(res.targets) if name.split("-")[0] in tip_frames]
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


@click.command()
@click.option("--frames", default=30, show_default=True, help="Frames of the synthetic open -> pinch -> power motion.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def demo(frames: int, as_json: bool) -> None:
    """List the robots, then retarget a synthetic hand (open -> pinch -> power) onto every hand and gripper.

    Hands with the vector and the DexPilot method (whose pinch projection closes the thumb on the index).
    For each robot: the fingertip error (hands: robot fingertip vectors vs the scaled human ones; grippers: the
    width error), joint-limit violations (must be 0), and how the thumb-index distance (hands) or the gripper
    width follows the human hand closing.
    """
    from dexshare.robot import list_robots, load_robot

    robots = []
    results: list[dict[str, Any]] = []
    for name in list_robots():
        robot = load_robot(name)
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
