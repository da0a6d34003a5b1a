"""``dexshare retarget`` (streamed Parquet) and ``dexshare bench video``."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.robot import load_robot

COLUMNS = ["frame", "timestamp", "detected", "q", "keypoints", "error", "action", "tracking_lost", "degenerate"]


def test_retarget_npy_streams_row_groups(tmp_path, human_keypoints_file):
    kp = np.load(human_keypoints_file)[:300].copy()
    kp[100:103] = np.nan  # frames without a hand
    src = tmp_path / "kp.npy"
    np.save(src, kp)
    out = tmp_path / "out" / "allegro.parquet"
    args = ["retarget", str(src), "--robot", "allegro_right", "--out", str(out), "--batch", "64", "--no-progress"]
    result = CliRunner().invoke(main, [*args, "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["frames"] == 300 and summary["detected"] == 297
    f = pq.ParquetFile(out)
    assert f.metadata.num_row_groups == 5 and f.schema_arrow.names == COLUMNS
    assert json.loads(f.schema_arrow.metadata[b"joint_names"]) == list(load_robot("allegro_right").joint_names)
    t = f.read().to_pydict()
    assert t["frame"] == list(range(300)) and np.allclose(t["timestamp"], np.arange(300) / 30.0)
    robot = load_robot("allegro_right")
    for i in range(300):
        assert len(t["q"][i]) == 16 and robot.within_limits(t["q"][i], tol=0.0)
        if 100 <= i < 103:
            assert not t["detected"][i] and t["keypoints"][i] is None and t["error"][i] is None
            assert t["tracking_lost"][i] and t["q"][i] == t["q"][99]
        else:
            assert t["detected"][i] and len(t["keypoints"][i]) == 63 and t["error"][i] >= 0
    assert not list(out.parent.glob("*.partial"))


def test_retarget_bad_inputs_are_clean_errors(tmp_path):
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((5, 20, 3)))
    out = tmp_path / "o.parquet"
    result = CliRunner().invoke(main, ["retarget", str(bad), "--robot", "allegro_right", "--out", str(out)])
    assert result.exit_code != 0 and "InvalidKeypointsError" in result.output and "(N, 21, 3)" in result.output
    assert not out.exists() and not list(tmp_path.glob("*.partial"))
    result = CliRunner().invoke(
        main, ["retarget", str(tmp_path / "nope.mp4"), "--robot", "allegro_right", "--out", str(out)]
    )
    assert result.exit_code != 0 and "VideoSourceError" in result.output and "camera index" in result.output


def test_retarget_video_to_gripper_and_arm(tmp_path, hand_video_file, hand_model_file):
    for robot, width in (("panda_gripper", 1), ("panda_arm", 8)):
        out = tmp_path / f"{robot}.parquet"
        result = CliRunner().invoke(
            main,
            [
                "retarget",
                str(hand_video_file),
                "--robot",
                robot,
                "--out",
                str(out),
                "--model",
                str(hand_model_file),
                "--max-frames",
                "20",
                "--no-progress",
            ],
        )
        assert result.exit_code == 0, result.output
        t = pq.read_table(out).to_pydict()
        assert t["frame"] == list(range(20)) and all(t["detected"])
        assert all(len(q) == width for q in t["q"]) and all(len(a) == 7 for a in t["action"])


def test_bench_video_json(hand_video_file, hand_model_file):
    result = CliRunner().invoke(
        main,
        [
            "bench",
            "video",
            "--video",
            str(hand_video_file),
            "--robot",
            "allegro_right",
            "--model",
            str(hand_model_file),
            "--max-frames",
            "30",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    row = json.loads(result.output.strip().splitlines()[-1])
    assert row["frames"] == 30 and row["detected_ratio"] == 1.0
    assert row["fps_raw_mediapipe"] > 0 and row["fps_pipeline"] > 0
    assert row["fps_raw_mediapipe"] == max(row["fps_raw_public_api"], row["fps_raw_direct"])
