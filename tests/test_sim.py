"""Invariants over every registered simulated task (real MuJoCo physics, real robot URDFs)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

os.environ.setdefault("MUJOCO_GL", "egl")

from dexshare.cli import main
from dexshare.errors import InvalidActionError, TaskNotResetError, UnknownFieldError, UnknownTaskError
from dexshare.sim import TaskConfig, list_tasks, make

TASKS = list_tasks()
EXPERT_SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def built() -> dict:
    return {}


def get(built: dict, name: str):
    if name not in built:
        built[name] = make(name)
    return built[name]


def test_six_tasks_registered():
    assert TASKS == sorted(
        ["gripper_pick_place", "gripper_drawer", "gripper_push_cube", "hand_pick_place", "hand_door", "hand_hammer"]
    )


@pytest.fixture(scope="module")
def cli_specs() -> dict:
    out = CliRunner().invoke(main, ["tasks", "--json"])
    assert out.exit_code == 0, out.output
    return {row["name"]: row for row in json.loads(out.output)["tasks"]}


@pytest.mark.parametrize("name", TASKS)
def test_shapes_match_cli(name, built, cli_specs):
    task = get(built, name)
    row = cli_specs[name]
    obs, info = task.reset(0)
    assert obs.dtype == np.float32 and obs.shape == (row["obs_size"],)
    assert row["action_size"] == (22 if row["robot"] == "allegro_right" else 7)
    assert sum(n for _, n in row["obs_layout"]) == row["obs_size"]
    obs, *_ = task.step(np.concatenate([np.zeros(6), info["fingers_cmd"]]))
    assert obs.shape == (row["obs_size"],)
    assert row["control_hz"] == 20.0 and row["physics_hz"] == 500.0


@pytest.mark.parametrize("name", TASKS)
def test_wrist_relative_points_follow_the_wrist(name, built):
    task = get(built, name)
    names = [n for n, _ in task.spec.obs_layout]
    ends = np.cumsum([k for _, k in task.spec.obs_layout])
    seg = {n: slice(e - k, e) for n, (_, k), e in zip(names, task.spec.obs_layout, ends, strict=True)}
    assert task.relative_points and names[-len(task.relative_points) :] == [
        f"{p}_from_wrist" for p in task.relative_points
    ]
    obs, info = task.reset(3)
    for _ in range(2):
        for p in task.relative_points:
            np.testing.assert_allclose(obs[seg[f"{p}_from_wrist"]], obs[seg[p]] - obs[seg["wrist_pos"]], atol=1e-6)
        obs, *_ = task.step(np.concatenate([[0.02, -0.01, 0.01], np.zeros(3), info["fingers_cmd"]]))


def test_a_relative_point_must_be_a_3d_segment():
    from dexshare.errors import UnknownChoiceError
    from dexshare.sim.tasks.gripper_drawer import GripperDrawer

    class Bad(GripperDrawer):
        relative_points = ("drawer_opening",)

    with pytest.raises(UnknownChoiceError, match="handle_pos"):
        Bad()


@pytest.mark.parametrize("name", TASKS)
def test_random_actions_stable(name, built):
    task = get(built, name)
    rng = np.random.default_rng(123)
    obs, info = task.reset(5)
    lo, hi = task._lower, task._upper
    for _ in range(500):
        a = np.concatenate(
            [
                rng.uniform(-task.config.max_dp, task.config.max_dp, 3),
                rng.uniform(-1, 1, 3) * task.config.max_dr / np.sqrt(3),
                rng.uniform(lo, hi),
            ]
        )
        obs, _, _, _, info = task.step(a)
        assert np.all(np.isfinite(obs))
        assert "dp" not in info["clipped"] and "dr" not in info["clipped"]
    assert task.sim_warnings() == {}
    assert np.all(np.isfinite(task.data.qpos)) and np.all(np.isfinite(task.data.qvel))


@pytest.mark.parametrize("name", TASKS)
def test_expert_succeeds_on_fixed_seeds(name, built):
    task = get(built, name)
    expert = task.make_expert()
    for seed in EXPERT_SEEDS:
        obs, info = task.reset(seed)
        expert.reset()
        for _ in range(task.horizon):
            action = expert.act(obs, info)
            assert action.shape == (task.action_size,)
            obs, reward, terminated, truncated, info = task.step(action)
            assert info["clipped"] == () or info["clipped"] == ("workspace",), info["clipped"]
            if terminated or truncated:
                break
        assert info["success"] and terminated and reward == 1.0, (seed, expert.phase, info["state"])


@pytest.mark.parametrize("name", TASKS)
def test_doing_nothing_does_not_succeed(name, built):
    task = get(built, name)
    for seed in (0, 1):
        _, info = task.reset(seed)
        assert not info["success"]
        hold = np.concatenate([np.zeros(6), info["fingers_cmd"]])
        for _ in range(task.horizon):
            _, reward, terminated, truncated, info = task.step(hold)
            assert not terminated and reward == 0.0
        assert truncated and not info["success"]


@pytest.mark.parametrize("name", TASKS)
def test_bad_actions_raise_before_the_simulator(name, built):
    task = get(built, name)
    _, info = task.reset(0)
    qpos, t = task.data.qpos.copy(), task.data.time
    good = np.concatenate([np.zeros(6), info["fingers_cmd"]])
    bad_nan = good.copy()
    bad_nan[2] = np.nan
    bad_inf = good.copy()
    bad_inf[-1] = np.inf
    for bad in (good[:-1], np.zeros(task.action_size + 1), good.reshape(1, -1), bad_nan, bad_inf, "abc", None):
        with pytest.raises(InvalidActionError):
            task.step(bad)
    assert task.data.time == t and np.array_equal(task.data.qpos, qpos)


def test_out_of_bounds_is_clipped_and_reported_or_raises():
    task = make("gripper_push_cube")
    obs, info = task.reset(0)
    a = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 1.0, 0.2])
    *_, info = task.step(a)
    assert set(info["clipped"]) == {"dp", "dr", "width"}
    assert np.allclose(info["T_world_wrist_cmd"][0, 3] - obs[0], task.config.max_dp, atol=0.02)
    strict = make("gripper_push_cube", strict_actions=True)
    strict.reset(0)
    with pytest.raises(InvalidActionError, match="out of bounds"):
        strict.step(a)


def test_registry_and_config_errors():
    with pytest.raises(UnknownTaskError, match="gripper_pick_place"):
        make("no_such_task")
    with pytest.raises(UnknownFieldError, match="horizon"):
        make("gripper_drawer", horizn=3)
    with pytest.raises(Exception, match="physics_dt"):
        TaskConfig(control_hz=30.0, physics_dt=0.002)
    with pytest.raises(TaskNotResetError):
        make("gripper_drawer").step(np.zeros(7))
    assert make("gripper_drawer", horizon=7).horizon == 7


def test_reset_is_seeded():
    task = make("hand_pick_place")
    a, _ = task.reset(3)
    b, _ = task.reset(3)
    c, _ = task.reset(4)
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_render_rgb():
    task = make("hand_door")
    task.reset(0)
    img = task.render(160, 120, camera="front")
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 5  # the scene is drawn, not a blank frame
    assert not np.array_equal(img, task.render(160, 120, camera="top"))
    task.close()


def test_objects_are_not_welded_or_attached():
    # Only the wrist is welded (to its mocap target); objects are free or jointed bodies moved by contact.
    import mujoco

    for name in TASKS:
        task = make(name)
        m = task.model
        for e in range(m.neq):
            if m.eq_type[e] == mujoco.mjtEq.mjEQ_WELD:
                names = {m.body(m.eq_obj1id[e]).name, m.body(m.eq_obj2id[e]).name}
                assert names == {"wrist_target", "robot/" + task.robot.config.wrist_frame}
        assert m.nmocap == 1
