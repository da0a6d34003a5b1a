"""The LeRobot v3.0 dataset reader: :class:`DexshareDataset` (committed episodes only).

The files and the commit protocol are described in :mod:`dexshare.datasets.writer`.
"""

from __future__ import annotations

import bisect
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.datasets import _atomic
from dexshare.datasets import lerobot_format as fmt
from dexshare.datasets._files import (
    EpisodeInfo,
    _features_from_info,
    _read_episode_rows,
    _read_info,
)
from dexshare.errors import (
    DatasetCorruptError,
    EpisodeNotFoundError,
    UnknownChoiceError,
    UnknownFeatureError,
)
from dexshare.extras import require

__all__ = ["DexshareDataset"]


class DexshareDataset:
    """Read a LeRobot v3.0 dataset folder (written by :class:`DatasetWriter`, or by lerobot without videos).

    Opening recovers from an interrupted commit when no writer holds the folder (:attr:`recovery` says what
    was done); with a writer active it reads the last committed state and ignores the writer's temp files.

    Attributes:
        fps, robot_type, features (per-frame, index columns included), tasks, episodes (:class:`EpisodeInfo`).

    """

    def __init__(self, root: str | Path, *, _recover: bool = True) -> None:
        require("pyarrow", extra="datasets")
        self.root = Path(root)
        self.recovery = _atomic.Recovery()
        if _recover:
            with _atomic.locked_if_free(self.root) as held:
                if held:
                    self.recovery = _atomic.recover(self.root)
        self._load()

    def _load(self) -> None:
        import pyarrow.parquet as pq

        root = str(self.root)
        info = _read_info(self.root)
        self.info = info
        self.fps = int(info["fps"])
        self.robot_type: str | None = info.get("robot_type")
        self.features = _features_from_info(info)
        n_ep, n_fr = int(info["total_episodes"]), int(info["total_frames"])
        tasks_path = self.root / fmt.TASKS_PATH
        if tasks_path.exists():
            t = pq.read_table(tasks_path)
            task_col = "task" if "task" in t.column_names else "__index_level_0__"
            order = np.argsort(t.column("task_index").to_numpy())
            self.tasks: tuple[str, ...] = tuple(t.column(task_col).to_pylist()[i] for i in order)
        else:
            self.tasks = ()
        stats_path = self.root / fmt.STATS_PATH
        self.stats = fmt.stats_from_json(json.loads(stats_path.read_text())) if stats_path.exists() else {}
        cols = [
            "episode_index",
            "tasks",
            "length",
            "data/chunk_index",
            "data/file_index",
            "dataset_from_index",
            "dataset_to_index",
            "meta/episodes/chunk_index",
            "meta/episodes/file_index",
        ]
        table = _read_episode_rows(self.root)
        rows = [] if table is None else table.to_pylist()
        rows = [{k: v for k, v in r.items() if not k.startswith("stats/")} for r in rows]
        if len(rows) != n_ep:
            raise DatasetCorruptError(root, f"info.json says {n_ep} episodes, meta/episodes holds {len(rows)}")
        self._rows = rows
        episodes = []
        start = 0
        for i, r in enumerate(rows):
            missing_cols = [c for c in cols if c not in r]
            if missing_cols:
                raise DatasetCorruptError(root, f"meta/episodes lacks columns {missing_cols}")
            if r["episode_index"] != i or r["dataset_from_index"] != start:
                raise DatasetCorruptError(root, f"episode row {i} is out of order (index {r['episode_index']})")
            start = r["dataset_to_index"]
            if start - r["dataset_from_index"] != r["length"]:
                raise DatasetCorruptError(root, f"episode {i}: length disagrees with its index range")
            path = fmt.DATA_PATH.format(chunk_index=r["data/chunk_index"], file_index=r["data/file_index"])
            extra = json.loads(r["extra"]) if r.get("extra") else {}
            episodes.append(
                EpisodeInfo(
                    index=i,
                    length=int(r["length"]),
                    task=r["tasks"][0] if r["tasks"] else "",
                    success=None if r.get("success") is None else bool(r["success"]),
                    mode=r.get("mode"),
                    operator=r.get("operator"),
                    round=None if r.get("round") is None else int(r["round"]),
                    from_index=int(r["dataset_from_index"]),
                    to_index=int(r["dataset_to_index"]),
                    data_file=path,
                    missing={k[8:]: int(v) for k, v in r.items() if k.startswith("missing/") and v is not None},
                    extra=extra,
                )
            )
        if start != n_fr:
            raise DatasetCorruptError(root, f"info.json says {n_fr} frames, the episodes cover {start}")
        self.episodes: tuple[EpisodeInfo, ...] = tuple(episodes)
        # Data files: each holds a contiguous run of episodes; check their row counts now (footers only).
        self._file_start: dict[str, int] = {}
        per_file: dict[str, int] = {}
        for e in episodes:
            self._file_start.setdefault(e.data_file, e.from_index)
            per_file[e.data_file] = per_file.get(e.data_file, 0) + e.length
        for rel, count in per_file.items():
            file_path = self.root / rel
            if not file_path.is_file():
                raise DatasetCorruptError(root, f"{rel} is missing")
            rows_in_file = pq.read_metadata(file_path).num_rows
            if rows_in_file != count:
                raise DatasetCorruptError(root, f"{rel} holds {rows_in_file} frames, its episodes {count}")
        self._starts = [e.from_index for e in episodes]
        self._cache: tuple[str, dict[str, np.ndarray]] | None = None

    def _last_file_indices(self) -> dict[str, int] | None:
        if not self._rows:
            return None
        r = self._rows[-1]
        return {
            "data_chunk": int(r["data/chunk_index"]),
            "data_file": int(r["data/file_index"]),
            "ep_chunk": int(r["meta/episodes/chunk_index"]),
            "ep_file": int(r["meta/episodes/file_index"]),
        }

    # ---------------------------------------------------------------------------------------------- queries
    @property
    def num_episodes(self) -> int:
        """Committed episodes."""
        return len(self.episodes)

    @property
    def num_frames(self) -> int:
        """Committed frames."""
        return self.episodes[-1].to_index if self.episodes else 0

    def __len__(self) -> int:
        return self.num_frames

    def __repr__(self) -> str:
        return f"DexshareDataset({str(self.root)!r}, episodes={self.num_episodes}, frames={self.num_frames})"

    def _file_arrays(self, rel: str) -> dict[str, np.ndarray]:
        import pyarrow.parquet as pq

        if self._cache is not None and self._cache[0] == rel:
            return self._cache[1]
        table = pq.read_table(self.root / rel)
        arrays = {}
        for name, feat in self.features.items():
            if name not in table.column_names:
                raise DatasetCorruptError(str(self.root), f"{rel} lacks column {name!r}")
            col = table.column(name).combine_chunks()
            if feat.shape == (1,):
                arrays[name] = col.to_numpy(zero_copy_only=False)
            else:
                arrays[name] = col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), feat.shape[0])
        self._cache = (rel, arrays)
        return arrays

    def _check_episode(self, index: Any) -> EpisodeInfo:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.num_episodes:
            raise EpisodeNotFoundError(index, self.num_episodes)
        return self.episodes[int(index)]

    def episode(self, index: int, features: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """The frames of one episode: ``{feature: (T, n) array}`` ((T,) for shape-(1,) features)."""
        e = self._check_episode(index)
        names = self._feature_names(features)
        arrays = self._file_arrays(e.data_file)
        lo = e.from_index - self._file_start[e.data_file]
        return {n: arrays[n][lo : lo + e.length].copy() for n in names}

    def hand_keypoints(self, index: int) -> np.ndarray:
        """``observation.hand_keypoints`` of one episode as (T, 21, 3) [m] (NaN where the operator had none)."""
        if "observation.hand_keypoints" not in self.features:
            raise UnknownFeatureError("observation.hand_keypoints", sorted(self.features))
        return self.episode(index, ["observation.hand_keypoints"])["observation.hand_keypoints"].reshape(-1, 21, 3)

    def frames(
        self, episodes: Iterable[int] | None = None, features: Iterable[str] | None = None
    ) -> dict[str, np.ndarray]:
        """The frames of several episodes (default: all), concatenated in episode order."""
        idx = list(range(self.num_episodes)) if episodes is None else list(episodes)
        names = self._feature_names(features)
        parts = [self.episode(i, names) for i in idx]
        if not parts:
            return {n: np.zeros((0, *self._row_shape(n)), dtype=self.features[n].dtype) for n in names}
        return {n: np.concatenate([p[n] for p in parts]) for n in names}

    def __getitem__(self, index: int) -> dict[str, np.ndarray]:
        """One frame by its global ``index``."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.num_frames:
            raise EpisodeNotFoundError(f"frame {index}", self.num_frames)
        ep = bisect.bisect_right(self._starts, int(index)) - 1
        e = self.episodes[ep]
        arrays = self._file_arrays(e.data_file)
        row = int(index) - self._file_start[e.data_file]
        return {n: arrays[n][row].copy() for n in self.features}

    def _row_shape(self, name: str) -> tuple[int, ...]:
        shape = self.features[name].shape
        return () if shape == (1,) else shape

    def _feature_names(self, features: Iterable[str] | None) -> list[str]:
        names = list(self.features) if features is None else list(features)
        for n in names:
            if n not in self.features:
                raise UnknownFeatureError(n, sorted(self.features))
        return names

    def select(
        self,
        *,
        success: bool | None = None,
        mode: str | None = None,
        operator: str | None = None,
        round: int | Iterable[int] | None = None,
    ) -> list[int]:
        """Indices of the episodes matching every given criterion (``round`` an int or a set of rounds)."""
        if mode is not None and mode not in fmt.EPISODE_MODES:
            raise UnknownChoiceError("episode mode", mode, fmt.EPISODE_MODES)
        rounds = None if round is None else ({round} if isinstance(round, int) else set(round))
        return [
            e.index
            for e in self.episodes
            if (success is None or e.success == success)
            and (mode is None or e.mode == mode)
            and (operator is None or e.operator == operator)
            and (rounds is None or e.round in rounds)
        ]

    def episode_stats(self, index: int) -> dict[str, dict[str, np.ndarray]]:
        """The per-episode statistics stored in ``meta/episodes`` (features with no valid frame are absent)."""
        e = self._check_episode(index)
        table = _read_episode_rows(self.root)
        row = table.slice(e.index, 1).to_pylist()[0]
        out: dict[str, dict[str, np.ndarray]] = {}
        for key, value in row.items():
            if key.startswith("stats/") and value is not None:
                _, name, stat = key.split("/")
                out.setdefault(name, {})[stat] = np.asarray(value)
        return out
