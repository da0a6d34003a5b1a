"""The dexterous hands beside Allegro (LEAP, Shadow, PSYONIC Ability, Unitree Dex3, OrcaHand), end to end.

Each registered hand: the shared recording retargets with 0 joint-limit violations, the FK round trip is within
0.5 mm, and its model is extracted at load time from its package (never copied). A hand whose package (the
``[hands]`` extra) is missing is skipped with the reason. Then mimic / passive joints, ``robots init`` and
``robots check``, and the bad inputs, each a named error.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import shared_file

import dexshare
import dexshare.robot
from dexshare.errors import (
    DexshareError,
    HandPackageNotFoundError,
    HandSideMismatchError,
    JointLimitsError,
    KinematicLoopError,
    MeshNotFoundError,
    MimicCycleError,
    MimicLeaderNotFoundError,
    MjcfFeatureError,
    NoFingertipCandidatesError,
    PassiveJointError,
    RobotYamlExistsError,
)
from dexshare.paths import robots_dir

NEW_HANDS = {
    "leap_right": "ghand",
    "leap_left": "ghand",
    "shadow_right": "gymnasium_robotics",
    "shadow_left": "gymnasium_robotics",
    "ability_right": None,
    "ability_left": None,
    "dex3_right": None,
    "dex3_left": None,
    "orca_right": "orca_arm",
    "orca_left": "orca_arm",
}
ROUNDTRIP_KNOWN: dict[str, str] = {}  # hand -> why its round trip is not yet within 0.5 mm (none today)


def _load(name):
    try:
        return dexshare.load_robot(name)
    except HandPackageNotFoundError as exc:
        pytest.skip(f"{name}: the [hands] extra is not installed ({exc})")


@pytest.fixture(scope="module")
def video():
    return np.load(shared_file("data/human_joint_right.npy"))


def test_every_new_hand_is_registered():
    assert set(NEW_HANDS) <= set(dexshare.robot.list_robots())
    sides = {n: dexshare.robot.load_robot_config(n).side for n in NEW_HANDS}
    assert all(sides[n] == n.rsplit("_", 1)[1] for n in NEW_HANDS)


def test_no_model_file_is_copied_into_the_repository():
    for name in NEW_HANDS:
        folder = robots_dir() / name
        assert sorted(p.name for p in folder.iterdir()) == ["robot.yaml"], folder


@pytest.mark.parametrize("name", list(NEW_HANDS))
def test_hand_retargets_the_recording_without_violations(name, video):
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import load_retargeter

    robot = _load(name)
    assert robot.geometric_side() in (None, robot.side)
    for method in ("vector", "position", "dexpilot"):
        rt = load_retargeter(robot, method)
        violations = 0
        for k in video[::3]:
            kp = HandKeypoints(k, side="right")
            res = rt.retarget(kp.mirrored() if robot.side == "left" else kp)
            violations += int(not robot.within_limits(res.q, tol=0.0))
            assert np.all(np.isfinite(res.q))
        assert violations == 0, (name, method)


@pytest.mark.parametrize("name", list(NEW_HANDS))
def test_hand_fk_round_trip_within_half_a_millimetre(name):
    from dexshare.retarget import load_retargeter

    if name in ROUNDTRIP_KNOWN:
        pytest.xfail(ROUNDTRIP_KNOWN[name])
    robot = _load(name)
    errors, within = _round_trips(robot, load_retargeter(robot, "vector"), 20)
    assert all(within)
    assert float(np.mean(errors)) <= 0.5e-3, float(np.mean(errors))


def _round_trips(robot, rt, poses: int) -> tuple[list[float], list[bool]]:
    """Per random FK pose (seeded): the mean fingertip error [m] of retargeting its keypoints back (8 frames from
    a reset), and whether the answer is within the joint limits."""
    rng = np.random.default_rng(0)
    errors, within = [], []
    for _ in range(poses):
        q = robot.random_q(rng)
        human = rt.human_keypoints_for(q)
        rt.reset()
        for _ in range(8):
            res = rt.retarget(human)
        within.append(robot.within_limits(res.q, tol=0.0))
        errors.append(float(np.linalg.norm(rt.fingertip_positions(res.q) - rt.fingertip_positions(q), axis=1).mean()))
    return errors, within


def test_leap_worst_round_trip_within_half_a_millimetre():
    """The worst of ``robots check``'s 50 round-trip poses on LEAP is within 0.5 mm: the fresh frame's restarts
    take the fingers out of the local minima that the even-fraction starts leave them in (the thumb on another
    branch, a finger held at a joint limit). Planted defect it catches: no restarts (``fresh_restarts=0``, what
    the restart loop amounts to if it never queues one): 0.96 mm, asserted below."""
    from dexshare.retarget import load_retargeter

    robot = _load("leap_right")

    def worst(**options):
        return max(_round_trips(robot, load_retargeter(robot, "vector", **options), 50)[0])

    assert worst() <= 0.5e-3
    assert worst(fresh_restarts=0) > 0.5e-3  # the poses are hard ones: without restarts a finger stays stuck


@pytest.mark.parametrize("hand", ["leap", "shadow"])
def test_mirrored_left_hand_is_the_right_one_reflected(hand, video):
    """A left hand from a package that ships only the right one: FK mirrors, and so does retargeting."""
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import load_retargeter

    right, left = _load(f"{hand}_right"), _load(f"{hand}_left")
    assert left.config.urdf.mirror and left.side == "left" and left.geometric_side() == "left"
    S = np.diag([1.0, -1.0, 1.0])
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = right.random_q(rng)
        a, b = right.fk(q), left.fk(q)
        for f in a:
            np.testing.assert_allclose(S @ a[f][:3, 3], b[f][:3, 3], atol=1e-9)
            np.testing.assert_allclose(S @ a[f][:3, :3] @ S, b[f][:3, :3], atol=1e-9)
    rt_r, rt_l = load_retargeter(right, "vector"), load_retargeter(left, "vector")
    for k in video[::40]:
        kp = HandKeypoints(k, side="right")
        np.testing.assert_allclose(rt_l.retarget(kp.mirrored()).q, rt_r.retarget(kp).q, atol=1e-6)


def test_mjcf_hand_is_extracted_at_load_time():
    robot = _load("shadow_right")
    assert robot.urdf_path.suffix == ".xml" and robot.nq == 22  # 24 joints less the 2 wrist joints above the palm
    assert robot.root_frame == "palm"
    assert {"FFJ0", "THJ4", "LFJ4"} <= set(robot.joint_names)


def test_hand_inside_a_humanoid_is_extracted():
    robot = _load("dex3_right")
    assert robot.nq == 7 and robot.root_frame == "right_hand_palm_link"
    assert not any("left" in n or "knee" in n for n in robot.joint_names)


# ------------------------------------------------------------------------------------------ mimic / passive
def test_passive_joints_follow_their_leader_and_are_not_in_the_action():
    robot = _load("ability_right")
    assert robot.nq == 6 and set(robot.passive_joint_names) == {
        f"Right_{f}_q2" for f in ("index", "middle", "ring", "pinky")
    }
    q = robot.neutral()
    q[robot.joint_names.index("Right_index_q1")] = 0.5
    full = robot.full_q(q)
    i2 = robot.model.idx_qs[robot.model.getJointId("Right_index_q2")]
    assert full[i2] == pytest.approx(1.05851325 * 0.5 + 0.72349796)


def test_leader_range_keeps_passive_joints_within_their_limits():
    robot = _load("ability_right")
    i = robot.joint_names.index("Right_index_q1")
    i2 = robot.model.idx_qs[robot.model.getJointId("Right_index_q2")]
    hi2 = robot.model.upperPositionLimit[i2]
    assert robot.upper[i] * 1.05851325 + 0.72349796 <= hi2 + 1e-9  # narrowed from the URDF's 2.094


def test_action_with_a_passive_joint_is_refused_by_name():
    robot = _load("ability_right")
    joints = {n: 0.1 for n in robot.joint_names}
    assert robot.q_from_joints(joints).shape == (6,)
    with pytest.raises(PassiveJointError, match=r"Right_index_q2.*Right_index_q1"):
        robot.q_from_joints({**joints, "Right_index_q2": 0.3})


def _human_variant(tmp_path, edit_yaml=None, edit_urdf=None):
    src = robots_dir() / "human_hand"
    dst = tmp_path / "variant"
    shutil.copytree(src, dst)
    if edit_urdf:
        urdf = dst / "human_hand.urdf"
        urdf.write_text(edit_urdf(urdf.read_text()))
    if edit_yaml:
        data = yaml.safe_load((dst / "robot.yaml").read_text())
        edit_yaml(data)
        (dst / "robot.yaml").write_text(yaml.safe_dump(data))
    return dst / "robot.yaml"


def test_passive_joint_in_action_joints_is_refused(tmp_path):
    def edit(d):
        d["mimic"] = {"index_dip_joint": {"joint": "index_pip_joint", "multiplier": 0.7}}
        d["action_joints"] = []

    robot = dexshare.load_robot(_human_variant(tmp_path, edit))
    assert "index_dip_joint" in robot.passive_joint_names and robot.nq == 19

    def edit2(d):
        edit(d)
        d["action_joints"] = ["index_dip_joint"]

    with pytest.raises(DexshareError, match="index_dip_joint"):
        dexshare.load_robot(_human_variant(tmp_path / "b", edit2))


def test_mimic_of_a_mimic_is_driven_through_its_root(tmp_path):
    def edit(d):
        d["mimic"] = {
            "index_dip_joint": {"joint": "index_pip_joint", "multiplier": 0.5},
            "index_pip_joint": {"joint": "index_mcp_flex_joint", "multiplier": 2.0, "offset": 0.1},
        }

    robot = dexshare.load_robot(_human_variant(tmp_path, edit))
    m = {x.joint: x for x in robot.mimics}["index_dip_joint"]
    assert m.leader == "index_mcp_flex_joint" and m.multiplier == pytest.approx(1.0) and m.offset == pytest.approx(0.05)


# ------------------------------------------------------------------------------------------ bad input
def test_mimic_cycle_is_named(tmp_path):
    def edit(d):
        d["mimic"] = {
            "index_dip_joint": {"joint": "index_pip_joint"},
            "index_pip_joint": {"joint": "index_dip_joint"},
        }

    with pytest.raises(MimicCycleError, match=r"human_hand.urdf.*index_"):
        dexshare.load_robot(_human_variant(tmp_path, edit))


def test_mimic_leader_not_found_is_named(tmp_path):
    with pytest.raises(MimicLeaderNotFoundError, match="no_such"):
        dexshare.load_robot(
            _human_variant(tmp_path, lambda d: d.update(mimic={"index_dip_joint": {"joint": "no_such"}}))
        )


def test_kinematic_loop_is_named(tmp_path):
    def edit(text):
        extra = (
            '<joint name="loop_joint" type="fixed"><parent link="index_finger_tip"/>'
            '<child link="index_finger_mcp"/></joint></robot>'
        )
        return text.replace("</robot>", extra)

    with pytest.raises(KinematicLoopError, match=r"human_hand.urdf.*loop_joint|index_finger_mcp"):
        dexshare.load_robot(_human_variant(tmp_path, edit_urdf=edit))


def test_joint_without_limits_is_named(tmp_path):
    def edit(text):
        import re

        return re.sub(r'(<joint name="index_pip_joint" type=")revolute', r"\1continuous", text)

    with pytest.raises(JointLimitsError, match="index_pip_joint"):
        dexshare.load_robot(_human_variant(tmp_path, edit_urdf=edit))


def test_mesh_that_does_not_resolve_is_named(tmp_path):
    def edit(text):
        return text.replace(
            '<link name="wrist">',
            '<link name="wrist"><visual><geometry><mesh filename="meshes/nowhere.stl"/></geometry></visual>',
            1,
        )

    with pytest.raises(MeshNotFoundError, match=r"wrist.*nowhere.stl"):
        dexshare.load_robot(_human_variant(tmp_path, edit_urdf=edit))


def test_left_right_mismatch_is_named(tmp_path):
    with pytest.raises(HandSideMismatchError, match=r"side: left.*right"):
        dexshare.load_robot(_human_variant(tmp_path, lambda d: d.update(side="left")))


def test_mjcf_feature_that_cannot_be_read_is_named(tmp_path):
    pytest.importorskip("mujoco", reason="MJCF models need the [sim] extra")
    from dexshare.robot.mjcf import mjcf_to_urdf

    (tmp_path / "ball.xml").write_text(
        '<mujoco><worldbody><body name="palm"><body name="f1" pos="0 0 0.05"><joint name="b" type="ball"/>'
        '<geom size="0.01"/></body></body></worldbody></mujoco>'
    )
    with pytest.raises(MjcfFeatureError, match=r"ball.xml.*'f1'.*'b'"):
        mjcf_to_urdf(tmp_path / "ball.xml", "palm")


def test_no_fingertip_candidates_is_named(tmp_path):
    from dexshare.robot.guess import guess_hand

    (tmp_path / "stick.urdf").write_text(
        '<robot name="stick"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
        '<child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    with pytest.raises(NoFingertipCandidatesError, match=r"stick.urdf"):
        guess_hand(tmp_path / "stick.urdf")


def test_missing_hand_package_names_the_extra(tmp_path):
    data = yaml.safe_load((robots_dir() / "orca_right" / "robot.yaml").read_text())
    data["urdf"]["package"] = "no_such_hand_package"
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(HandPackageNotFoundError, match=r"dexshare\[hands\]"):
        dexshare.load_robot(tmp_path / "robot.yaml")


# ------------------------------------------------------------------------------------------ init + check
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dexshare.cli", *args], capture_output=True, text=True)


def test_robots_init_and_check_a_hand_no_yaml_describes(tmp_path, video):
    """A newcomer's path: a standalone hand URDF -> `robots init` -> one YAML edit -> `robots check` passes."""
    from dexshare.robot.urdf import load_urdf_xml, package_dir

    try:
        urdf = package_dir("orca_arm") / "orcabot.urdf"
    except HandPackageNotFoundError as exc:
        pytest.skip(str(exc))
    # One hand, wrist included, as its own URDF file (meshes absolute): no robot.yaml describes this file.
    (tmp_path / "my_hand.urdf").write_text(load_urdf_xml(urdf, "orcahand_right_ForeArmStructure-Model_e18f2368"))
    out = _cli("robots", "init", str(tmp_path / "my_hand.urdf"), "--json")
    assert out.returncode == 0, out.stderr
    guessed = json.loads(out.stdout.strip().splitlines()[-1])
    assert guessed["side"] == "right" and guessed["urdf"]["root_link"].endswith("Carpals_8d1f1041")  # wrist skipped
    assert set(guessed["fingertips"]) == {"thumb", "index", "middle", "ring", "pinky"}
    again = _cli("robots", "init", str(tmp_path / "my_hand.urdf"))
    assert again.returncode != 0 and "RobotYamlExistsError" in again.stderr and "--force" in again.stderr
    # The one edit: a scaling measured on one's own hand.
    path = tmp_path / "robot.yaml"
    text = path.read_text()
    path.write_text(text.replace(f"scaling: {guessed['scaling']}", "scaling: 0.75"))
    out = _cli(
        "robots",
        "check",
        str(path),
        "--keypoints",
        str(shared_file("data/human_joint_right.npy")),
        "--roundtrip-samples",
        "10",
        "--json",
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["passed"] and report["joint_limit_violations"] == 0 and report["roundtrip_mean_mm"] <= 0.5
    assert report["self_collisions"].get("frames", 0) > 0 or "skipped" in report["self_collisions"]
    page = Path(report["html"])
    assert page.is_file() and page.stat().st_size > 10_000


def test_robots_init_never_overwrites_without_force(tmp_path):
    from dexshare.robot.urdf import load_urdf_xml

    (tmp_path / "h.urdf").write_text(load_urdf_xml(_load("dex3_right").urdf_path, "right_hand_palm_link"))
    (tmp_path / "robot.yaml").write_text("keep me")
    from click.testing import CliRunner

    from dexshare.cli import main

    res = CliRunner().invoke(main, ["robots", "init", str(tmp_path / "h.urdf")])
    assert res.exit_code != 0 and (tmp_path / "robot.yaml").read_text() == "keep me"
    assert RobotYamlExistsError.__name__ in res.output
    res = CliRunner().invoke(main, ["robots", "init", str(tmp_path / "h.urdf"), "--force"])
    assert res.exit_code == 0, res.output
    assert yaml.safe_load((tmp_path / "robot.yaml").read_text())["side"] == "right"


@pytest.mark.parametrize("name", ["shadow_right", "orca_left"])
def test_video_to_joints_to_page(name, tmp_path):
    """The shared video through MediaPipe, the filters and the guard onto a new hand, then its page."""
    import itertools

    pytest.importorskip("mediapipe", reason="the video needs the [vision] extra")
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.retarget import load_retargeter
    from dexshare.retarget.pipeline import RetargetPipeline
    from dexshare.viz import palm_facing_wrist_pose, render_episode

    robot = _load(name)
    video, model = shared_file("data/human_hand_video.mp4"), shared_file("models/hand_landmarker.task")
    pipe = RetargetPipeline(load_retargeter(robot, mirror=robot.side == "left"))  # the video shows a right hand
    with MediaPipeHandEstimator(video, model_path=str(model)) as est:
        steps = list(pipe.run(itertools.islice(est.frames(), 90), overlap=True))
    detected = [s for s in steps if s.detected]
    assert len(detected) > 60
    assert all(robot.within_limits(s.q, tol=0.0) for s in steps)
    q = np.stack([s.q for s in steps])
    kp = np.stack([s.keypoints if s.keypoints is not None else np.full((21, 3), np.nan) for s in steps])
    T = np.repeat(palm_facing_wrist_pose(robot)[None], len(steps), axis=0)
    page = render_episode(robot, q, q, kp, T_world_wrist=T, html=tmp_path / f"{name}.html")
    assert page.path.is_file() and page.html_bytes > 10_000
