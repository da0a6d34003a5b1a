import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dexshare.errors import (
    DegenerateKeypointsError,
    HandednessError,
    InvalidKeypointsError,
    RetargetError,
    UnknownChoiceError,
)
from dexshare.hand import HandKeypoints
from dexshare.hand.synthetic import SyntheticHand, flexion_q, pose_q
from dexshare.retarget import load_retargeter

HANDS = ["allegro_right", "allegro_left", "human_hand"]


def _roundtrips(rt, seed: int, poses: int) -> list[tuple[float, dict]]:
    """Random in-limit q -> the human keypoints that map to it -> 8 retarget frames: (mean tip error [m], info)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(poses):
        q_true = rt.robot.random_q(rng)
        human = rt.human_keypoints_for(q_true)
        rt.reset()
        for _ in range(8):
            res = rt.retarget(human)
            assert rt.robot.within_limits(res.q, tol=0.0)
        err = np.linalg.norm(rt.fingertip_positions(res.q) - rt.fingertip_positions(q_true), axis=1).mean()
        out.append((float(err), res.info))
    return out


@pytest.mark.parametrize("robot", HANDS)
def test_roundtrip_every_hand(robot):
    errs = [err for err, _ in _roundtrips(load_retargeter(robot, "vector"), 0, 10)]
    assert np.mean(errs) < 0.5e-3, errs


@pytest.mark.parametrize("robot", ["allegro_right", "allegro_left"])
def test_dexpilot_roundtrip_is_exact_where_no_pinch_is_projected(robot):
    trips = _roundtrips(load_retargeter(robot, "dexpilot"), 1, 30)
    # a thumb-finger pair within pinch_on_m is moved to contact, by design: those poses are not exact
    projected = sum(any(info["pinch"].values()) for _, info in trips)
    free = [err for err, info in trips if not any(info["pinch"].values())]
    assert len(free) >= 20 and projected >= 1
    assert np.mean(free) < 0.5e-3, free


@pytest.mark.parametrize("method", ["position", "dexpilot"])
def test_other_methods_track_human_hand(method):
    rt = load_retargeter("human_hand", method)
    hand = SyntheticHand()
    for q in (pose_q("open"), pose_q("power")):
        rt.reset()
        for _ in range(8):
            res = rt.retarget(hand.clean_keypoints(q).positions)
        assert res.error.max() < 0.01 and rt.robot.within_limits(res.q)


def test_dexpilot_closes_thumb_index_on_pinch():
    rt = load_retargeter("allegro_right", "dexpilot")
    hand = SyntheticHand()
    gaps = {}
    for name in ("open", "pinch"):
        rt.reset()
        for _ in range(10):
            res = rt.retarget(hand.clean_keypoints(pose_q(name)))
        tips = rt.fingertip_positions(res.q)
        gaps[name] = float(np.linalg.norm(tips[0] - tips[1]))
        assert res.info["pinch"]["index"] == (name == "pinch")
    assert gaps["pinch"] < 0.03 and gaps["pinch"] < 0.4 * gaps["open"], gaps


@pytest.mark.parametrize("robot", ["allegro_right", "human_hand"])
def test_synthetic_flexion_is_preserved(robot):
    rt = load_retargeter(robot, "vector")
    hand = SyntheticHand()
    fingers = list(rt.robot.config.fingertips)  # thumb first
    long = [f for f in fingers if f != "thumb"]
    for flexed in long:
        flex = np.array([0.0] + [1.0 if f == flexed else 0.0 for f in ("index", "middle", "ring", "pinky")])
        rt.reset()
        for _ in range(8):
            res = rt.retarget(hand.clean_keypoints(flexion_q(flex)))
        tips = rt.fingertip_positions(res.q)
        dist = dict(zip(fingers, np.linalg.norm(tips, axis=1), strict=True))
        rt.reset()
        for _ in range(8):
            res0 = rt.retarget(hand.clean_keypoints(flexion_q(np.zeros(5))))
        dist0 = dict(zip(fingers, np.linalg.norm(rt.fingertip_positions(res0.q), axis=1), strict=True))
        shrink = {f: dist0[f] - dist[f] for f in long}
        assert max(shrink, key=shrink.get) == flexed, shrink
        assert shrink[flexed] > 0.02


def test_left_keypoints_on_right_robot():
    kp = SyntheticHand("left").clean_keypoints(pose_q("open"))
    with pytest.raises(HandednessError, match="mirror=True"):
        load_retargeter("allegro_right").retarget(kp)
    res = load_retargeter("allegro_right", mirror=True).retarget(kp)
    assert res.q.shape == (16,)
    assert load_retargeter("allegro_left").retarget(kp).q.shape == (16,)


def test_bad_input_and_choices():
    rt = load_retargeter("allegro_right")
    with pytest.raises(InvalidKeypointsError):
        rt.retarget(np.full((21, 3), np.nan))
    with pytest.raises(InvalidKeypointsError):
        rt.retarget(np.zeros((5, 3)))
    with pytest.raises(UnknownChoiceError, match="dexpilot"):
        load_retargeter("allegro_right", "gripper")
    with pytest.raises(UnknownChoiceError, match="placo"):
        load_retargeter("allegro_right", solver="nope")
    with pytest.raises(UnknownChoiceError, match="arm"):
        load_retargeter("panda_arm", "vector")
    from dexshare.retarget.arm import ArmRetargeter

    with pytest.raises(RetargetError, match="not an arm"):
        ArmRetargeter(rt.robot, rt.config)


def test_gripper_aperture():
    rt = load_retargeter("panda_gripper")
    hand = SyntheticHand()
    w = {n: rt.retarget(hand.clean_keypoints(pose_q(n))).action[-1] for n in ("open", "power", "pinch")}
    assert w["open"] > w["power"] > w["pinch"] >= 0.0
    assert rt.robot.within_limits(rt.q)


def test_wrist_delta_action():
    rt = load_retargeter("allegro_right")
    hand = SyntheticHand()
    T0 = np.eye(4)
    T1 = np.eye(4)
    T1[:3, 3] = [0.01, -0.02, 0.0]
    a0 = rt.retarget(hand.clean_keypoints(pose_q("open"), T0)).action
    a1 = rt.retarget(hand.clean_keypoints(pose_q("open"), T1)).action
    assert a0.shape == (22,) and np.all(a0[:6] == 0)
    np.testing.assert_allclose(a1[:3], [0.01, -0.02, 0.0], atol=1e-9)
    np.testing.assert_allclose(a1[3:6], 0.0, atol=1e-9)


def test_placo_solver_runs_within_limits():
    rt = load_retargeter("allegro_right", solver="placo")
    res = rt.retarget(SyntheticHand().clean_keypoints(pose_q("power")))
    assert rt.robot.within_limits(res.q) and np.all(np.isfinite(res.error))


_RT = {}


@settings(max_examples=40, deadline=None)
@given(
    kind=st.sampled_from(["zeros", "collinear", "far", "noise"]),
    noise=arrays(np.float64, (21, 3), elements=st.floats(-1.0, 1.0)),
    method=st.sampled_from(["vector", "position", "dexpilot"]),
)
def test_every_finite_input_gives_joints_within_limits_or_a_named_error(kind, noise, method):
    """Any finite input: in-limit joints, or (for points that are no hand of the robot's side, in metres) a
    named keypoint error; all zeros and collinear points are degenerate and always raise."""
    rt = _RT.setdefault(method, load_retargeter("allegro_right", method))
    if kind == "zeros":
        pts = np.zeros((21, 3))
    elif kind == "collinear":
        pts = np.outer(np.linspace(0, 1, 21), noise[0])
    elif kind == "far":
        pts = SyntheticHand().clean_keypoints(pose_q("open")).positions + np.array([10.0, 0.0, 0.0])
    else:
        pts = noise
    if kind in ("zeros", "collinear"):
        with pytest.raises(DegenerateKeypointsError):
            rt.retarget(HandKeypoints(pts, frame="camera"))
        return
    try:
        res = rt.retarget(HandKeypoints(pts, frame="camera"))
    except (InvalidKeypointsError, HandednessError) as exc:
        assert kind == "noise", exc
        return
    assert np.all(np.isfinite(res.q)) and rt.robot.within_limits(res.q, tol=0.0)
    assert np.all(np.isfinite(res.error)) and np.all(np.isfinite(res.action))
