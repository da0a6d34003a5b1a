import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dexshare.datasets import lerobot_format as fmt
from dexshare.datasets.lerobot_format import Feature, dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter
from dexshare.errors import (
    DatasetCorruptError,
    DatasetError,
    DatasetLockedError,
    DatasetMismatchError,
    DatasetNotFoundError,
    EpisodeNotFoundError,
    EpisodeStateError,
    InvalidFieldError,
    InvalidFrameError,
    MissingFeatureError,
    UnknownChoiceError,
    UnknownFeatureError,
)

STATE, ACT = 9, 22


def _frame(rng, t, kp_every=3):
    return {
        "observation.state": rng.normal(size=STATE),
        "action": rng.normal(size=ACT),
        "action.human": rng.normal(size=ACT),
        "gamma": np.array([rng.uniform()]),
        "observation.hand_keypoints": rng.normal(size=(21, 3)) * 0.05 if t % kp_every else None,
    }


def _record(root, lengths, *, seed=0, tasks=("pick the cube", "open the door"), **writer_kw):
    """Write episodes of the given lengths; return what was written, frame by frame."""
    rng = np.random.default_rng(seed)
    frames = []
    infos = []
    with DatasetWriter(
        root, fps=20, features=dexshare_features(STATE, ACT), robot_type="allegro_right", **writer_kw
    ) as w:
        for e, n in enumerate(lengths):
            for t in range(n):
                f = _frame(rng, t)
                w.add_frame(f)
                frames.append(f)
            infos.append(
                w.end_episode(
                    task=tasks[e % len(tasks)],
                    success=e % 3 != 1,
                    mode="human" if e == 0 else "shared",
                    operator="noisy(sim)",
                    round_index=e // 2,
                    extra={"seed": e},
                )
            )
    return frames, infos


def _stacked(frames, name):
    rows = []
    for f in frames:
        v = f[name]
        rows.append(np.full(63, np.nan) if v is None else np.asarray(v, dtype=np.float32).reshape(-1))
    return np.stack(rows)


def test_round_trip_values_indices_and_episode_metadata(tmp_path):
    root = tmp_path / "ds"
    frames, infos = _record(root, [12, 7, 15])
    ds = DexshareDataset(root)
    assert ds.recovery.clean
    assert (ds.num_episodes, ds.num_frames, len(ds)) == (3, 34, 34)
    assert ds.fps == 20 and ds.robot_type == "allegro_right"
    assert ds.tasks == ("pick the cube", "open the door")
    got = ds.frames()
    for name in ("observation.state", "action", "action.human", "observation.hand_keypoints"):
        np.testing.assert_array_equal(got[name], _stacked(frames, name).astype(np.float32))
    np.testing.assert_array_equal(got["gamma"], np.array([f["gamma"][0] for f in frames], dtype=np.float32))
    np.testing.assert_array_equal(got["index"], np.arange(34))
    np.testing.assert_array_equal(got["episode_index"], np.repeat([0, 1, 2], [12, 7, 15]))
    np.testing.assert_array_equal(got["frame_index"], np.concatenate([np.arange(12), np.arange(7), np.arange(15)]))
    np.testing.assert_array_equal(got["task_index"], np.repeat([0, 1, 0], [12, 7, 15]))
    np.testing.assert_allclose(ds.episode(1)["timestamp"], np.arange(7) / 20, atol=1e-6)
    assert ds.episodes == tuple(infos)
    e1 = ds.episodes[1]
    assert (e1.success, e1.mode, e1.round, e1.operator, e1.extra) == (False, "shared", 0, "noisy(sim)", {"seed": 1})
    assert e1.missing == {"observation.hand_keypoints": 3}  # t = 0, 3, 6
    assert ds.hand_keypoints(2).shape == (15, 21, 3) and np.isnan(ds.hand_keypoints(2)[0]).all()
    assert ds.select(success=True) == [0, 2] and ds.select(mode="human") == [0] and ds.select(round_index={1}) == [2]
    frame = ds[13]
    assert int(frame["episode_index"]) == 1 and int(frame["frame_index"]) == 1
    np.testing.assert_array_equal(frame["action"], np.asarray(frames[13]["action"], dtype=np.float32))


def test_layout_is_lerobot_v3(tmp_path):
    root = tmp_path / "ds"
    _record(root, [5, 6])
    for rel in (
        "meta/info.json",
        "meta/stats.json",
        "meta/tasks.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "data/chunk-000/file-000.parquet",
    ):
        assert (root / rel).is_file(), rel
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (2, 11, 2)
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["splits"] == {"train": "0:2"} and info["chunks_size"] == 1000
    feats = info["features"]
    assert feats["observation.hand_keypoints"]["shape"] == [63]
    assert feats["observation.hand_keypoints"]["names"][:3] == ["wrist.x", "wrist.y", "wrist.z"]
    assert feats["gamma"] == {"dtype": "float32", "shape": [1], "names": None}
    for name in fmt.INDEX_FEATURES:
        assert name in feats
    data = pq.read_table(root / "data/chunk-000/file-000.parquet")
    assert set(data.column_names) == set(feats)
    action_type = data.schema.field("action").type
    assert pa.types.is_fixed_size_list(action_type) and action_type.list_size == 22
    assert action_type.value_type == pa.float32()
    assert str(data.schema.field("gamma").type) == "float"
    eps = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet")
    for col in (
        "episode_index",
        "tasks",
        "length",
        "data/chunk_index",
        "data/file_index",
        "dataset_from_index",
        "dataset_to_index",
        "meta/episodes/chunk_index",
        "meta/episodes/file_index",
        "stats/action/mean",
        "stats/observation.hand_keypoints/q99",
        "success",
        "mode",
        "operator",
        "round",
    ):
        assert col in eps.column_names, col
    tasks = pq.read_table(root / "meta/tasks.parquet")
    assert tasks.column("task").to_pylist() == ["pick the cube", "open the door"]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]


def test_stats_match_numpy_and_skip_missing_keypoints(tmp_path):
    root = tmp_path / "ds"
    frames, _ = _record(root, [10, 4, 9])
    ds = DexshareDataset(root)
    for name in ("action", "observation.state", "observation.hand_keypoints"):
        x = _stacked(frames, name).astype(np.float32).astype(np.float64)
        x = x[~np.isnan(x).any(axis=1)]
        s = ds.stats[name]
        np.testing.assert_allclose(s["mean"], x.mean(axis=0), atol=1e-9)
        np.testing.assert_allclose(s["std"], x.std(axis=0), atol=1e-9)
        np.testing.assert_array_equal(s["min"], x.min(axis=0))
        np.testing.assert_array_equal(s["max"], x.max(axis=0))
        assert s["count"].tolist() == [len(x)]
        assert set(s) == set(fmt.STAT_KEYS)
    assert ds.stats["observation.hand_keypoints"]["count"][0] == 23 - (4 + 2 + 3)
    ep = ds.episode_stats(1)
    np.testing.assert_allclose(ep["action"]["q50"], np.median(_stacked(frames[10:14], "action"), axis=0), atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, 12), min_size=1, max_size=5), st.integers(0, 2**31))
def test_aggregated_stats_equal_stats_of_the_union(sizes, seed):
    rng = np.random.default_rng(seed)
    parts = [rng.normal(size=(n, 3)) * rng.uniform(0.1, 5) + rng.normal() for n in sizes]
    agg = fmt.aggregate_stats([fmt.feature_stats(p) for p in parts])
    whole = fmt.feature_stats(np.concatenate(parts))
    for key in ("min", "max", "mean", "std", "count"):
        np.testing.assert_allclose(agg[key], whole[key], atol=1e-9)


def test_files_roll_over_and_reopen_appends(tmp_path):
    root = tmp_path / "ds"
    # ~1 MiB files: episodes of 1500 frames (~0.7 MiB each in memory) force a new file almost every episode.
    _record(root, [1500, 1500, 1500], data_files_size_mb=1, chunks_size=2)
    ds = DexshareDataset(root)
    files = sorted({e.data_file for e in ds.episodes})
    assert files[0] == "data/chunk-000/file-000.parquet" and len(files) >= 2
    assert any("chunk-001" in f for f in files) or len(files) == 2
    with DatasetWriter(root) as w:  # fps, features and robot type come from info.json
        assert w.total_episodes == 3 and w.total_frames == 4500
        w.add_frame(observation_state=np.zeros(STATE), action=np.ones(ACT), action_human=np.ones(ACT), gamma=1.0)
        info = w.end_episode(task="new task", success=True, mode="shared", operator="agent", round_index=3)
    assert (info.index, info.from_index, info.to_index) == (3, 4500, 4501)
    ds = DexshareDataset(root)
    assert ds.num_episodes == 4 and ds.tasks[-1] == "new task"
    assert ds.episode(3)["observation.hand_keypoints"].shape == (1, 63)
    assert np.isnan(ds.episode(3)["observation.hand_keypoints"]).all()
    np.testing.assert_array_equal(ds.episode(0)["index"], np.arange(1500))


def test_chunk_rollover(tmp_path):
    root = tmp_path / "ds"
    _record(root, [1500] * 4, data_files_size_mb=1, chunks_size=2)
    ds = DexshareDataset(root)
    assert "data/chunk-001/file-000.parquet" in {e.data_file for e in ds.episodes}
    assert ds.num_frames == 6000 and ds.frames(features=["index"])["index"].tolist() == list(range(6000))


def test_reopen_with_other_settings_is_rejected(tmp_path):
    root = tmp_path / "ds"
    _record(root, [3])
    with pytest.raises(DatasetMismatchError, match="fps"):
        DatasetWriter(root, fps=30)
    with pytest.raises(DatasetMismatchError, match="features"):
        DatasetWriter(root, features=dexshare_features(STATE + 1, ACT))
    with pytest.raises(DatasetMismatchError, match="robot_type"):
        DatasetWriter(root, robot_type="panda_gripper")


def test_one_writer_at_a_time(tmp_path):
    root = tmp_path / "ds"
    w = DatasetWriter(root, fps=10, features={"action": (2,)})
    with pytest.raises(DatasetLockedError):
        DatasetWriter(root)
    w.add_frame(action=[1.0, 2.0])
    w.end_episode(task="t", success=True, mode="human", operator="me")
    ds = DexshareDataset(root)  # a reader is fine while the writer is open
    assert ds.num_episodes == 1
    w.close()
    DatasetWriter(root).close()


def test_bad_frames_name_what_is_valid(tmp_path):
    w = DatasetWriter(tmp_path / "ds", fps=10, features=dexshare_features(STATE, ACT))
    ok = {"observation_state": np.zeros(STATE), "action": np.zeros(ACT), "action_human": np.zeros(ACT), "gamma": 0.0}
    with pytest.raises(UnknownFeatureError, match=r"valid features: .*action_human"):
        w.add_frame(**ok, actoin=np.zeros(ACT))
    with pytest.raises(MissingFeatureError, match="gamma"):
        w.add_frame(observation_state=np.zeros(STATE), action=np.zeros(ACT), action_human=np.zeros(ACT))
    with pytest.raises(InvalidFrameError, match=r"shape \(21,\)"):
        w.add_frame(**{**ok, "action": np.zeros(21)})
    with pytest.raises(InvalidFrameError, match="non-finite"):
        w.add_frame(**{**ok, "action": np.full(ACT, np.nan)})
    with pytest.raises(InvalidFrameError, match=r"\(21, 3\)"):
        w.add_frame(**ok, hand_keypoints=np.zeros((20, 3)))
    with pytest.raises(EpisodeStateError, match="no frames"):
        w.end_episode(task="t", success=True, mode="human", operator="me")
    w.add_frame(**ok, timestamp=0.5)
    with pytest.raises(InvalidFrameError, match="after the previous"):
        w.add_frame(**ok, timestamp=0.5)
    with pytest.raises(UnknownChoiceError, match="human, shared"):
        w.end_episode(task="t", success=True, mode="assisted", operator="me")
    with pytest.raises(InvalidFieldError, match="round"):
        w.end_episode(task="t", success=True, mode="human", operator="me", round_index=-1)
    with pytest.raises(EpisodeStateError, match="uncommitted"):
        w.close()
    assert w.discard_episode() == 1
    w.close()
    with pytest.raises(EpisodeStateError, match="closed"):
        w.add_frame(**ok)
    with pytest.raises(InvalidFieldError, match="index column"):
        DatasetWriter(tmp_path / "other", fps=10, features={"index": (1,)})
    with pytest.raises(InvalidFieldError, match="dtype"):
        Feature((3,), "float16")


def test_discarded_and_unfinished_episodes_leave_no_trace(tmp_path):
    root = tmp_path / "ds"
    with DatasetWriter(root, fps=10, features={"action": (2,)}) as w:
        w.add_frame(action=[0, 1])
        w.end_episode(task="t", success=True, mode="human", operator="me")
        w.add_frame(action=[5, 5])
        w.discard_episode()
        w.add_frame(action=[2, 3])
        w.end_episode(task="t", success=False, mode="shared", operator="me")
    with pytest.raises(RuntimeError), DatasetWriter(root) as w:  # an exception inside: the open episode is dropped
        w.add_frame(action=[9, 9])
        raise RuntimeError("operator crashed")
    ds = DexshareDataset(root)
    assert ds.frames()["action"].tolist() == [[0, 1], [2, 3]]


def test_reader_errors(tmp_path):
    with pytest.raises(DatasetNotFoundError):
        DexshareDataset(tmp_path / "nothing")
    root = tmp_path / "ds"
    _record(root, [4, 4])
    ds = DexshareDataset(root)
    with pytest.raises(EpisodeNotFoundError, match=r"0 \.\. 1"):
        ds.episode(2)
    with pytest.raises(UnknownFeatureError, match=r"observation\.state"):
        ds.episode(0, ["observation.image"])
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("x")
    with pytest.raises(DatasetNotFoundError, match="not empty"):
        DatasetWriter(tmp_path / "junk", fps=10, features={"action": (2,)})
    info = json.loads((root / "meta/info.json").read_text())
    info["total_frames"] += 1
    (root / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetCorruptError, match="frames"):
        DexshareDataset(root)
    info["codebase_version"] = "v2.1"
    (root / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(UnknownChoiceError, match=r"v3\.0"):
        DexshareDataset(root)
    assert issubclass(DatasetCorruptError, DatasetError)


def test_leftover_temp_files_are_ignored_and_cleaned(tmp_path):
    root = tmp_path / "ds"
    _record(root, [5])
    half = root / "data/chunk-000/file-000.parquet.tmp-123-deadbeef"
    half.write_bytes(b"PAR1 half a file")
    (root / "meta/info.json.tmp-123-deadbeef").write_text('{"codebase_version": ')
    ds = DexshareDataset(root)
    assert ds.num_episodes == 1
    assert sorted(ds.recovery.removed_temp_files) == [
        "data/chunk-000/file-000.parquet.tmp-123-deadbeef",
        "meta/info.json.tmp-123-deadbeef",
    ]
    assert not half.exists()


def test_bench_dataset_prints_one_json_line():
    from click.testing import CliRunner

    from dexshare.cli import main

    result = CliRunner().invoke(main, ["bench", "dataset", "--episodes", "3", "--frames", "20", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.output)
    assert row["episodes"] == 3 and row["data_files"] == 1 and row["commit_ms_mean"] > 0
