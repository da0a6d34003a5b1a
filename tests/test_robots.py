import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import dexshare
import dexshare.robot
from dexshare.errors import (
    DexshareError,
    FrameNotFoundError,
    HandPackageNotFoundError,
    InvalidFieldError,
    InvalidJointsError,
    MissingFieldError,
    UnknownFieldError,
    UnknownRobotError,
    UrdfNotFoundError,
)
from dexshare.paths import robots_dir

REQUIRED = {"allegro_right", "allegro_left", "panda_gripper", "panda_arm", "human_hand"}
ROBOTS = dexshare.robot.list_robots()


def _load(name):
    """The robot, or a skip naming the [hands] extra where its model's package is not installed."""
    try:
        return dexshare.load_robot(name)
    except HandPackageNotFoundError as exc:
        pytest.skip(str(exc))


def test_required_robots_registered():
    assert REQUIRED <= set(ROBOTS)


@pytest.mark.parametrize("name", ROBOTS)
def test_robot_loads(name):
    robot = _load(name)
    assert robot.nq == len(robot.joint_names) > 0
    assert np.all(robot.lower < robot.upper)
    assert robot.within_limits(robot.neutral())
    poses = robot.fk(robot.neutral())
    assert set(robot.config.fingertips.values()) <= set(poses)
    for T in poses.values():
        assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
        assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_pinocchio_fk_matches_yourdfpy(name):
    robot = _load(name)
    rng = np.random.default_rng(42)
    frames = list(dict.fromkeys([*robot.named_frames, *robot.frame_names]))
    frames = [f for f in frames if f in robot.urdf.link_map]
    for _ in range(20):
        q = robot.random_q(rng)
        a, b = robot.fk(q, frames), robot.fk_yourdfpy(q, frames)
        for f in frames:
            assert np.abs(a[f][:3, 3] - b[f][:3, 3]).max() < 1e-6, f
            assert np.abs(a[f][:3, :3] - b[f][:3, :3]).max() < 1e-6, f


def test_panda_gripper_mimic_finger_follows_leader():
    robot = dexshare.load_robot("panda_gripper")
    T = robot.fk([0.03])
    y_left, y_right = T["panda_leftfinger"][1, 3], T["panda_rightfinger"][1, 3]
    assert y_left == pytest.approx(0.03) and y_right == pytest.approx(-0.03)
    assert robot.root_frame == "panda_hand"


def test_human_hand_has_21_keypoint_frames_in_mediapipe_order():
    robot = dexshare.load_robot("human_hand")
    assert sorted(robot.config.keypoints.values()) == list(range(21))
    kp = robot.frame_positions(robot.neutral(), list(robot.config.keypoints))
    assert np.allclose(kp[0], 0) and kp[9][2] > 0.09  # wrist at the origin, middle MCP along +z
    assert kp[5][1] > 0 > kp[17][1]  # index on +y (radial), pinky on -y


def test_human_hand_urdf_matches_generator():
    sys.path.insert(0, str(robots_dir() / "human_hand"))
    try:
        import make_urdf
    finally:
        sys.path.pop(0)
    assert (robots_dir() / "human_hand" / "human_hand.urdf").read_text() == make_urdf.build_urdf()


def test_q_validation():
    robot = dexshare.load_robot("allegro_right")
    with pytest.raises(InvalidJointsError, match=r"shape \(16,\)"):
        robot.fk(np.zeros(3))
    with pytest.raises(InvalidJointsError, match="non-finite"):
        robot.fk(np.full(16, np.nan))
    with pytest.raises(FrameNotFoundError, match="palm_link"):
        robot.fk(robot.neutral(), ["no_such_frame"])


def test_unknown_robot_lists_valid_names():
    with pytest.raises(UnknownRobotError) as exc:
        dexshare.load_robot("allegro_rihgt")
    for name in REQUIRED:
        assert name in str(exc.value)


def _write_variant(tmp_path: Path, name: str, edit) -> Path:
    src = robots_dir() / "human_hand"
    dst = tmp_path / name
    shutil.copytree(src, dst)
    data = yaml.safe_load((dst / "robot.yaml").read_text())
    edit(data)
    (dst / "robot.yaml").write_text(yaml.safe_dump(data))
    return dst / "robot.yaml"


def test_user_robot_from_yaml_path(tmp_path):
    path = _write_variant(tmp_path, "my_hand", lambda d: d.update(name="my_hand"))
    robot = dexshare.load_robot(path)
    assert robot.name == "my_hand" and robot.nq == 20


def test_register_user_robot(tmp_path):
    path = _write_variant(tmp_path, "registered_hand", lambda d: d.update(name="registered_hand"))
    dexshare.robot.register_robot(path)
    assert "registered_hand" in dexshare.robot.list_robots()
    assert dexshare.load_robot("registered_hand").nq == 20
    with pytest.raises(DexshareError, match="already registered"):
        dexshare.robot.register_robot(path)


@pytest.mark.parametrize(
    ("edit", "error", "pattern"),
    [
        (lambda d: d.pop("wrist_frame"), MissingFieldError, "wrist_frame"),
        (lambda d: d.update(fingertps=d.pop("fingertips")), UnknownFieldError, "fingertips"),
        (lambda d: d.update(kind="hnd"), InvalidFieldError, "hand"),
        (lambda d: d.update(scaling="big"), InvalidFieldError, "number"),
        (lambda d: d["urdf"].update(path="nowhere.urdf"), UrdfNotFoundError, "nowhere.urdf"),
        (lambda d: d["fingertips"].update(thumb="thumb_tipp"), FrameNotFoundError, "thumb_tip"),
        (lambda d: d.update(action_joints=["no_joint"]), DexshareError, "index_pip_joint"),
    ],
)
def test_bad_robot_yaml_raises_named_error(tmp_path, edit, error, pattern):
    path = _write_variant(tmp_path, "bad", edit)
    with pytest.raises(error) as exc:
        dexshare.load_robot(path)
    assert re.search(pattern, str(exc.value)), str(exc.value)


def test_cli_robots_json():
    out = subprocess.run(
        [sys.executable, "-m", "dexshare.cli.__main__", "robots", "--json"], capture_output=True, text=True, check=True
    ).stdout
    rows = json.loads(out)["robots"]
    assert REQUIRED <= {r["name"] for r in rows}
    by_name = {r["name"]: r for r in rows}
    assert by_name["allegro_right"]["dof"] == 16 and by_name["allegro_left"]["side"] == "left"
