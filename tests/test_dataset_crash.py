"""Crash safety: a recorder process SIGKILLed mid-episode or mid-commit loses at most that episode."""

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np

from dexshare.datasets._atomic import JOURNAL, temp_files
from dexshare.datasets.lerobot_format import dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter

RECORDER = textwrap.dedent(
    """
    import os, signal, sys, time
    import numpy as np
    from dexshare.datasets.lerobot_format import dexshare_features
    from dexshare.datasets.writer import DatasetWriter

    root, committed, where = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    rng = np.random.default_rng(1)
    w = DatasetWriter(root, fps=30, features=dexshare_features(6, 7), robot_type="panda_gripper")

    def frame():
        w.add_frame(observation_state=rng.normal(size=6), action=rng.normal(size=7),
                    action_human=rng.normal(size=7), gamma=0.25, hand_keypoints=rng.normal(size=(21, 3)))

    def die(*_):
        os.kill(os.getpid(), signal.SIGKILL)

    for e in range(committed):
        for _ in range(8 + e):
            frame()
        w.end_episode(task="push", success=True, mode="shared", operator="sim", round_index=0)
    for _ in range(5):
        frame()
    if where == "mid_episode":
        print("READY", flush=True)
        time.sleep(60)
    staged = []
    if where == "while_staging":  # killed after 2 of the commit's new files are written to temp files
        w._on_stage = lambda target: (staged.append(target), len(staged) == 2 and die())
    if where == "after_commit_point":  # killed after the journal is in place, before any rename
        w._before_apply = die
    w.end_episode(task="push", success=False, mode="shared", operator="sim", round_index=1)
    print("NOT KILLED", flush=True)
    """
)


def _run_recorder(tmp_path, root, committed, where):
    script = tmp_path / "recorder.py"
    script.write_text(RECORDER)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(root), str(committed), where], stdout=subprocess.PIPE, text=True
    )
    if where == "mid_episode":
        line = proc.stdout.readline()
        assert line.strip() == "READY"
        proc.send_signal(signal.SIGKILL)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == -signal.SIGKILL, (proc.returncode, out)
    assert "NOT KILLED" not in out


def _append_one_and_reload(root, expected_before):
    with DatasetWriter(root) as w:
        assert w.total_episodes == expected_before
        for _ in range(4):
            w.add_frame(
                observation_state=np.ones(6), action=np.ones(7), action_human=np.ones(7), gamma=0.0, hand_keypoints=None
            )
        w.end_episode(task="push", success=True, mode="human", operator="after-crash", round_index=2)
    ds = DexshareDataset(root)
    assert ds.num_episodes == expected_before + 1
    assert ds.episodes[-1].operator == "after-crash"
    np.testing.assert_array_equal(ds.frames()["index"], np.arange(ds.num_frames))
    return ds


def test_sigkill_mid_episode_keeps_every_committed_episode(tmp_path):
    root = tmp_path / "ds"
    _run_recorder(tmp_path, root, committed=3, where="mid_episode")
    ds = DexshareDataset(root)
    assert ds.num_episodes == 3 and [e.length for e in ds.episodes] == [8, 9, 10]
    assert ds.recovery.clean  # nothing was on disk for the open episode
    _append_one_and_reload(root, 3)


def test_sigkill_while_staging_rolls_back_that_episode(tmp_path):
    root = tmp_path / "ds"
    _run_recorder(tmp_path, root, committed=2, where="while_staging")
    assert len(temp_files(root)) == 2  # the half-done commit's temp files are there
    ds = DexshareDataset(root)
    assert ds.num_episodes == 2 and ds.num_frames == 17
    assert len(ds.recovery.removed_temp_files) == 2 and not ds.recovery.rolled_forward
    assert temp_files(root) == []
    _append_one_and_reload(root, 2)


def test_sigkill_after_the_commit_point_rolls_forward(tmp_path):
    root = tmp_path / "ds"
    _run_recorder(tmp_path, root, committed=2, where="after_commit_point")
    assert (root / JOURNAL).exists()
    info = json.loads((root / "meta/info.json").read_text())
    assert info["total_episodes"] == 2  # the renames had not happened yet
    ds = DexshareDataset(root)
    assert ds.recovery.rolled_forward and ds.recovery.renamed == 4  # data, episodes, stats, info (the task exists)
    assert ds.num_episodes == 3 and ds.episodes[-1].length == 5 and ds.episodes[-1].success is False
    assert not (root / JOURNAL).exists()
    _append_one_and_reload(root, 3)


def test_sigkill_on_the_first_episode_leaves_a_loadable_empty_dataset(tmp_path):
    root = tmp_path / "ds"
    _run_recorder(tmp_path, root, committed=0, where="while_staging")
    ds = DexshareDataset(root)
    assert ds.num_episodes == 0 and ds.num_frames == 0
    assert ds.frames(features=["action"])["action"].shape == (0, 7)
    _append_one_and_reload(root, 0)


def test_reader_does_not_touch_an_active_writers_temp_files(tmp_path):
    root = tmp_path / "ds"
    w = DatasetWriter(root, fps=10, features=dexshare_features(2, 3, hand_keypoints=False))
    w.add_frame(observation_state=[0, 0], action=[1, 2, 3], action_human=[1, 2, 3], gamma=0.5)
    w.end_episode(task="t", success=True, mode="shared", operator="me")
    live = root / f"data/chunk-000/file-000.parquet.tmp-{os.getpid()}-live"  # a temp of this (live) writer
    live.write_bytes(b"being written")
    ds = DexshareDataset(root)  # its writer runs: read the committed state, leave its temps alone
    assert ds.num_episodes == 1 and live.exists() and ds.recovery.clean
    w.close()
