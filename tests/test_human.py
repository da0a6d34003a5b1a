"""SimulatedHuman: every task steps through the whole SDK stack; the round trip is faithful; dropouts are held."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.hand.calibration import CALIBRATION_PATH, calibrated_noise
from dexshare.hand.synthetic import SyntheticHand, VisionNoise
from dexshare.operators import make_operator
from dexshare.operators.human import T_WORLD_CAMERA, SimulatedHuman, SkillLevel, gripper_aperture_table
from dexshare.operators.skill import EXPERT, at_severity
from dexshare.sim import list_tasks, make

TASKS = list_tasks()
IDEAL = SkillLevel("ideal")
HEAVY = VisionNoise(jitter_m=0.002, dropout_prob=0.3, depth_bias_m=0.01, lag_frames=2)


@pytest.fixture(scope="module")
def tasks() -> dict:
    built = {name: make(name) for name in TASKS}
    yield built
    for t in built.values():
        t.close()


def run(task, op, seed: int, steps: int | None = None):
    obs, info = task.reset(seed=seed)
    op.reset(seed)
    outs, infos = [], [info]
    for _ in range(steps or task.horizon):
        out = op.act(obs, info)
        outs.append(out)
        obs, _, terminated, truncated, info = task.step(out.action)
        infos.append(info)
        if terminated or truncated:
            break
    return outs, infos


@pytest.mark.parametrize("name", TASKS)
def test_every_task_steps_with_heavy_noise(tasks, name):
    task = tasks[name]
    op = SimulatedHuman(task, "novice", noise=HEAVY, seed=3)
    outs, _ = run(task, op, seed=1, steps=25)
    assert len(outs) == 25
    lost = [o.info["tracking_lost"] for o in outs]
    assert any(lost) and not all(lost)  # 30 % dropouts over 25 steps, fixed seed
    prev = None
    for out in outs:
        assert out.action.shape == (task.action_size,)
        assert np.isfinite(out.action).all()
        assert out.info["phase"] and out.info["skill"] == "novice"
        if out.info["tracking_lost"]:
            assert out.hand_keypoints is None
            assert np.array_equal(out.action[:6], np.zeros(6))  # no wrist motion on a dropout
            if prev is not None:
                assert np.allclose(out.action[6:], prev.action[6:])  # fingers held
        else:
            assert out.hand_keypoints is not None and out.hand_keypoints.shape == (21, 3)
            assert np.allclose(out.hand_keypoints[0], 0.0, atol=1e-9)  # canonical wrist frame: wrist at the origin
        prev = out


@pytest.mark.parametrize("name", TASKS)
def test_ideal_operator_reproduces_the_expert_wrist_motion(tasks, name):
    """No motor error, no vision noise: the retargeted wrist delta is the expert's, through camera and fit."""
    task = tasks[name]
    op = SimulatedHuman(task, IDEAL, noise=None)
    expert = task.make_expert()
    obs, info = task.reset(seed=0)
    op.reset(0)
    expert.reset()
    for _ in range(20):
        a_e = expert.act(obs, info)
        out = op.act(obs, info)
        assert np.allclose(out.action[:6], a_e[:6], atol=1e-9)
        assert np.allclose(out.info["intent"], a_e)
        if task.spec.robot == "panda_gripper" and not out.info["aperture_saturated"]:
            assert out.action[6] == pytest.approx(a_e[6], abs=2e-4)  # width -> aperture -> width
        obs, _, terminated, truncated, info = task.step(out.action)
        if terminated or truncated:
            break


@pytest.mark.parametrize(
    ("name", "seed"),
    [("gripper_pick_place", 0), ("gripper_drawer", 0), ("gripper_push_cube", 0), ("hand_pick_place", 0)],
)
def test_expert_without_vision_noise_succeeds(tasks, name, seed):
    task = tasks[name]
    op = SimulatedHuman(task, "expert", noise=None, seed=0)
    _, infos = run(task, op, seed=seed)
    assert infos[-1]["success"]


def test_expert_with_calibrated_noise_and_dropouts_closes_the_loop(tasks):
    """30 % dropouts, 2 frames of lag: the operator watching the robot still completes the drawer at times.

    The wrist motion made during a dropout is lost (the delta restarts without a jump); only feedback on the
    robot's observed wrist makes it up. Over seeds 0-9 this succeeds 4 times in 10 (without the failure modes
    too: the dropouts decide), against 10 in 10 without dropouts.
    """
    task = tasks["gripper_drawer"]
    noise = VisionNoise(jitter_m=0.00106, dropout_prob=0.3, lag_frames=2)
    op = SimulatedHuman(task, "expert", noise=noise, seed=0)
    wins, lost = 0, 0
    for seed in range(10):
        outs, infos = run(task, op, seed=seed)
        wins += bool(infos[-1]["success"])
        lost += sum(o.info["tracking_lost"] for o in outs)
    assert wins >= 3
    assert lost > 0


def test_same_seed_same_actions_different_seed_different(tasks):
    task = tasks["hand_door"]
    op = SimulatedHuman(task, "novice", noise="calibrated", seed=5)
    a = np.stack([o.action for o in run(task, op, seed=2, steps=15)[0]])
    b = np.stack([o.action for o in run(task, op, seed=2, steps=15)[0]])
    op2 = SimulatedHuman(task, "novice", noise="calibrated", seed=6)
    c = np.stack([o.action for o in run(task, op2, seed=2, steps=15)[0]])
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_hand_closure_renders_the_expert_finger_intent(tasks):
    from dexshare.sim.tasks.hand_grasp import HAND_CLOSED, HAND_OPEN

    op = SimulatedHuman(tasks["hand_pick_place"], IDEAL, noise=None)
    assert op.finger_pose(HAND_OPEN)[1]["closure"] == pytest.approx(0.0)
    assert op.finger_pose(HAND_CLOSED)[1]["closure"] == pytest.approx(1.0)
    q, info = op.finger_pose(0.5 * (HAND_OPEN + HAND_CLOSED))
    assert info["closure"] == pytest.approx(0.5) and not info["closure_saturated"]
    from dexshare.hand.synthetic import pose_q

    assert np.allclose(q, 0.5 * (pose_q("open") + pose_q("power")))


def test_gripper_aperture_inverts_the_retargeter(tasks):
    op = SimulatedHuman(tasks["gripper_pick_place"], IDEAL, noise=None)
    _s, d = gripper_aperture_table()
    assert np.all(np.diff(d) > 0)
    for width in (0.0, 0.02, 0.04, 0.06):
        q, info = op.finger_pose(np.array([width]))
        assert not info["aperture_saturated"]
        kp = SyntheticHand().clean_keypoints(q)
        op.retargeter.reset()
        assert op.retargeter.retarget(kp).action[6] == pytest.approx(width, abs=2e-4)
    assert op.finger_pose(np.array([0.08]))[1]["aperture_saturated"]  # beyond the open hand's 8.4 cm


def test_depth_error_and_drift_follow_the_skill(tasks):
    """The per-episode depth error and the tracker drift are drawn with the skill's spreads."""
    task = tasks["gripper_push_cube"]
    spread = {}
    for level in (EXPERT, at_severity(4.0, "severe")):
        op = SimulatedHuman(task, level, noise=None, seed=0)
        depth, drift = [], []
        for seed in range(60):
            op.reset(seed)
            depth.append(op.failures.depth_e)
            drift.append(op.failures.drift_p)
        spread[level.name] = (float(np.std(depth)), float(np.std(drift)))
        assert spread[level.name][0] == pytest.approx(level.depth_error, rel=0.3)
        assert spread[level.name][1] == pytest.approx(level.tracker_drift_m, rel=0.3)
    assert spread["severe"][0] > 10 * spread["expert"][0]


def test_reaction_delay_delays_the_motion(tasks):
    task = tasks["gripper_drawer"]
    delayed = SimulatedHuman(task, SkillLevel("slow", reaction_time_s=0.2), noise=None)  # 4 steps at 20 Hz
    outs, _ = run(task, delayed, seed=0, steps=6)
    for o in outs[:4]:
        assert np.allclose(o.action[:6], 0.0, atol=1e-9)  # nothing has reached the hand yet
    assert np.linalg.norm(outs[4].action[:3]) > 1e-3


def test_calibrated_noise_is_the_committed_file():
    data = json.loads(CALIBRATION_PATH.read_text())
    n = calibrated_noise(data["control_hz"])
    assert n.jitter_m == data["vision_noise"]["jitter_m"]
    assert n.dropout_prob == data["vision_noise"]["dropout_prob"]
    assert n.lag_frames == data["vision_noise"]["lag_frames"]
    assert calibrated_noise(100.0).lag_frames == round(data["lag_s"] * 100.0)
    assert "dexshare calibrate --video" in data["command"]


def test_registry_and_describe(tasks):
    op = make_operator("simulated_human", task=tasks["gripper_drawer"], skill="novice", noise=None)
    assert isinstance(op, SimulatedHuman)
    d = op.describe()
    assert d["skill"]["name"] == "novice" and d["T_world_camera"] == T_WORLD_CAMERA.tolist()
    assert json.dumps(d)


def test_bad_input_is_a_named_error_listing_choices(tasks):
    task = tasks["gripper_drawer"]
    with pytest.raises(UnknownChoiceError, match="expert, novice, typical"):
        SimulatedHuman(task, "pro")
    with pytest.raises(InvalidFieldError, match="calibrated"):
        SimulatedHuman(task, noise="loud")
    with pytest.raises(InvalidFieldError, match="tracker_drift_m"):
        SkillLevel(tracker_drift_m=-0.1)
    with pytest.raises(InvalidFieldError, match="reaction_time_s"):
        SkillLevel(reaction_time_s="slow")  # type: ignore[arg-type]
    with pytest.raises(InvalidFieldError, match="closure_error"):
        SkillLevel(closure_error=1.5)
    with pytest.raises(InvalidFieldError, match="task"):
        SimulatedHuman(42)  # type: ignore[arg-type]
    op = SimulatedHuman(task, noise=None)
    op.reset(0)
    obs, _ = task.reset(seed=0)
    with pytest.raises(InvalidFieldError, match="T_world_wrist_cmd"):
        op.act(obs, {})


@pytest.mark.parametrize("name", ["gripper_pick_place", "hand_door"])
def test_a_scene_outside_the_task_raises_a_named_error(tasks, name):
    from dexshare.errors import ExpertInputError

    task = tasks[name]
    for op in (SimulatedHuman(task, "expert", noise=None), make_operator("expert", task=task)):
        obs, info = task.reset(0)
        op.reset(0)
        bad = obs.copy()
        bad[1] = np.nan
        with pytest.raises(ExpertInputError, match="wrist_pos"):
            op.act(bad, info)
        far = obs.copy()
        names = [n for n, _ in task.spec.obs_layout]
        point = task.make_expert().points[0]
        at = sum(k for n, k in task.spec.obs_layout[: names.index(point)])
        far[at + 2] = -1.0  # a tracked object 1 m under the table
        op.reset(0)
        with pytest.raises(ExpertInputError, match="workspace box"):
            op.act(far, info)


def test_the_operator_goes_on_from_where_the_robot_is(tasks):
    # Whatever moved the robot (here a burst of commands the operator did not make), its next intent is the
    # expert's on the scene as it now is: the same as a fresh operator's that starts there.
    task = tasks["gripper_pick_place"]
    op = SimulatedHuman(task, IDEAL, noise=None)
    obs, info = task.reset(2)
    op.reset(2)
    op.act(obs, info)
    for _ in range(6):
        obs, *_, info = task.step(np.array([0.02, -0.02, 0.01, 0.0, 0.0, 0.1, 0.02]))
    expert = task.make_expert()
    out = op.act(obs, info)
    np.testing.assert_allclose(out.info["intent"], expert.act(obs), atol=1e-12)
