"""`dexshare viz episode`: a real dataset written by dexshare.datasets, rendered to a page."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import dexshare
from dexshare.cli import main
from dexshare.errors import DexshareError, InvalidViewInputError
from dexshare.viz.dataset_view import integrate_wrist, load_episode


@pytest.fixture
def dataset(tmp_path):
    from dexshare.datasets import DatasetWriter, dexshare_features

    robot = dexshare.load_robot("allegro_right")
    rng = np.random.default_rng(0)
    T = 12
    root = tmp_path / "data"
    a = np.concatenate(
        [rng.normal(0, 0.01, (T, 3)), rng.normal(0, 0.05, (T, 3)), [robot.random_q(rng) for _ in range(T)]], 1
    )
    a_h = a + np.concatenate([np.zeros((T, 6)), rng.normal(0, 0.1, (T, 16))], 1)
    kp = rng.normal(0, 0.05, (T, 21, 3))
    with DatasetWriter(
        root, fps=15, features=dexshare_features(state_dim=4, action_dim=22), robot_type="allegro_right"
    ) as w:
        for i in range(T):
            w.add_frame(observation_state=np.zeros(4), action=a[i], action_human=a_h[i], gamma=np.array([0.5]),
                        hand_keypoints=None if i == 3 else kp[i])  # fmt: skip
        w.end_episode(task="pick", success=True, mode="shared", operator="test", round_index=1)
    return root, robot, a, a_h


def test_integrate_wrist_composes_deltas():
    from scipy.spatial.transform import Rotation

    a = np.zeros((2, 22))
    a[0, :3] = [0.1, 0, 0]
    a[1, 3:6] = [0, 0, np.pi / 2]
    T = integrate_wrist(a)
    np.testing.assert_allclose(T[0][:3, 3], [0.1, 0, 0])
    np.testing.assert_allclose(T[1][:3, :3], Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(T[1][:3, 3], [0.1, 0, 0])  # p' = p + dp; a rotation does not move the wrist


def test_load_episode_reads_fingers_keypoints_and_wrists(dataset):
    root, robot, a, a_h = dataset
    ep = load_episode(root, 0, robot)
    np.testing.assert_allclose(ep.q_shared, a[:, 6:], atol=1e-6)  # float32 storage
    np.testing.assert_allclose(ep.q_human, a_h[:, 6:], atol=1e-6)
    assert np.isnan(ep.keypoints[3]).all() and not np.isnan(ep.keypoints[4]).any()
    np.testing.assert_allclose(ep.T_world_wrist_shared[-1][:3, 3], a[:, :3].sum(0), atol=1e-5)
    assert ep.fps == 15 and "not stored" in ep.info["not_drawn"]
    with pytest.raises(InvalidViewInputError, match="hand robot"):
        load_episode(root, 0, dexshare.load_robot("panda_gripper"))
    with pytest.raises(DexshareError):
        load_episode(root, 5, robot)


def test_cli_viz_episode(dataset, tmp_path):
    root, *_ = dataset
    page = tmp_path / "ep.html"
    result = CliRunner().invoke(main, ["viz", "episode", str(root), "--episode", "0", "--html", str(page), "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.output.strip().splitlines()[-1])
    assert row["frames"] == 12 and row["fps"] == 15 and row["robot"] == "allegro_right"
    assert row["hidden_frames"] == {"skeleton": [3]} and page.stat().st_size == row["html_bytes"]
    bad = CliRunner().invoke(main, ["viz", "episode", str(root), "--episode", "7", "--html", str(page)])
    assert bad.exit_code != 0 and "Error" in bad.output
