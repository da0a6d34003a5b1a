"""``dexshare robots check``: retarget recorded keypoints and random FK poses onto a robot; one report, one page.

The report: time per frame, the aligned fingertip error (each finger's tip target placed from the robot's finger
base), joint-limit violations (recording and round trip), the FK round trip (random in-limit q -> keypoints ->
retarget -> fingertip distance), self-collisions between fingers on every n-th retargeted frame (the URDF's
collision geometry, pinocchio + coal), and an HTML page: the white hand retargeted from the recording with the
orange keypoint skeleton over it, the cyan hand at the round trip's poses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import VideoSourceError


def self_collision_frames(robot: Any, qs: np.ndarray) -> dict[str, Any]:
    """How many of ``qs`` (n, nq) bring links of two different fingers into collision (pinocchio + coal).

    Pairs are the collision geometries below two different fingers' base joints (the palm and one finger's own
    links are left out), less those already touching at the neutral pose. Returns ``{"frames": n, "colliding": k,
    "pairs": P, "pairs_overlapping_at_neutral": E}``, or ``{"skipped": reason}``.
    """
    import pinocchio as pin

    try:
        geom = pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, pin.GeometryType.COLLISION)
    except (RuntimeError, ValueError) as exc:
        return {"skipped": f"pinocchio cannot read the collision geometry: {exc}"}
    model = robot.model

    def finger_of(joint_id: int) -> int:
        base = 0
        while joint_id > 0:
            base, joint_id = joint_id, int(model.parents[joint_id])
        return base

    fingers = [finger_of(int(g.parentJoint)) for g in geom.geometryObjects]
    for i in range(len(fingers)):
        for j in range(i + 1, len(fingers)):
            if fingers[i] and fingers[j] and fingers[i] != fingers[j]:
                geom.addCollisionPair(pin.CollisionPair(i, j))
    if not geom.collisionPairs:
        return {"skipped": "no collision geometry on two different fingers"}
    # Pairs that touch at the neutral pose already overlap in the model itself (adjacent knuckles): left out, as
    # a simulator's contact exclusions do.
    gdata = pin.GeometryData(geom)
    pin.computeCollisions(model, robot.data, geom, gdata, robot.full_q(robot.neutral()), False)
    overlapping = [k for k, res in enumerate(gdata.collisionResults) if res.isCollision()]
    for k in reversed(overlapping):
        geom.removeCollisionPair(geom.collisionPairs[k])
    if not geom.collisionPairs:
        return {"skipped": "every pair of fingers' collision geometry overlaps at the neutral pose"}
    gdata = pin.GeometryData(geom)
    colliding, counts = 0, np.zeros(len(geom.collisionPairs), dtype=int)
    for q in qs:
        colliding += int(pin.computeCollisions(model, robot.data, geom, gdata, robot.full_q(q), False))
        counts += [res.isCollision() for res in gdata.collisionResults]
    names = [
        f"{geom.geometryObjects[p.first].name} / {geom.geometryObjects[p.second].name}" for p in geom.collisionPairs
    ]
    top = {names[k]: int(counts[k]) for k in np.argsort(-counts)[:3] if counts[k] > 0}
    return {
        "frames": len(qs),
        "colliding": colliding,
        "most_colliding_pairs": top,
        "pairs": len(geom.collisionPairs),
        "pairs_overlapping_at_neutral": len(overlapping),
    }


def check_robot(
    robot_yaml: str | Path,
    *,
    method: str = "vector",
    keypoints_file: str | Path,
    roundtrip_samples: int = 50,
    collision_every: int = 10,
    html_path: str | Path | None = None,
    max_roundtrip_mm: float = 0.5,
) -> dict[str, Any]:
    """Check a hand: the report of the module docstring; ``passed`` is 0 violations and round trip within bound."""
    import time

    from dexshare.cli.bench_retarget import _measure
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import load_retargeter
    from dexshare.robot import load_robot

    robot = load_robot(robot_yaml)
    path = Path(keypoints_file)
    if not path.is_file():
        raise VideoSourceError(str(path), "no such keypoints file (pass --keypoints or set $DEXSHARE_KEYPOINTS)")
    data = np.load(path)
    kps = [HandKeypoints(k, side="right") for k in data]
    if robot.side == "left":
        kps = [k.mirrored() for k in kps]
    positions = np.stack([k.positions for k in kps])
    load_retargeter(robot, method).retarget(kps[0])  # loads the compiled solver before timing
    rt = load_retargeter(robot, method)
    t0 = time.perf_counter()
    measured: dict[str, Any] = _measure(rt, positions, roundtrip_samples, 8)
    elapsed = time.perf_counter() - t0
    rt.reset()
    qs = np.stack([rt.retarget(k).q for k in positions])
    collisions = self_collision_frames(robot, qs[:: max(1, collision_every)])
    rng = np.random.default_rng(0)
    q_round = np.stack([robot.random_q(rng) for _ in range(len(qs))])
    report: dict[str, Any] = {
        "robot": robot.name,
        "robot_yaml": str(Path(robot_yaml)),
        "side": robot.side,
        "method": method,
        "frames": len(data),
        "actuated_joints": robot.nq,
        "passive_joints": list(robot.passive_joint_names),
        **measured,
        "ms_per_joint": round(measured["median_ms"] / robot.nq, 5),
        "self_collisions": collisions,
        "check_s": round(elapsed, 2),
    }
    report["passed"] = bool(
        measured["joint_limit_violations"] == 0 and measured["roundtrip_mean_mm"] <= max_roundtrip_mm
    )
    try:
        from dexshare.viz import palm_facing_wrist_pose, render_episode

        out = Path(html_path) if html_path else Path(robot_yaml).resolve().parent / f"{robot.name}_check.html"
        step = max(1, len(qs) // 150)
        n = len(qs[::step])
        render = render_episode(
            robot,
            qs[::step],
            q_round[::step],
            positions[::step],
            T_world_wrist=np.repeat(palm_facing_wrist_pose(robot)[None], n, axis=0),
            html=out,
            title=f"dexshare robots check: {robot.name}",
            caption=f"white: {robot.name} retargeted ({method}) from {path.name}, orange: its keypoints; cyan: "
            "random in-limit poses of the round trip",
        )
        report["html"] = str(render.path)
    except ImportError as exc:  # pragma: no cover - [viz] missing
        report["html"] = f"skipped: {exc}"
    return report
