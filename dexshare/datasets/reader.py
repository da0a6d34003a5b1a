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
    _read_stats,
    _read_tasks,
    _videos_from_info,
    check_data_schema,
    read_parquet,
    read_parquet_metadata,
)
from dexshare.errors import (
    DatasetCorruptError,
    DatasetInfoError,
    EpisodeNotFoundError,
    UnknownChoiceError,
    UnknownFeatureError,
)
from dexshare.extras import require

__all__ = ["DexshareDataset"]


class DexshareDataset:
    """Read a LeRobot v3.0 dataset folder (written by :class:`DatasetWriter`, or by lerobot).

    A reader sees committed episodes only, the files of one commit at a time, also while a writer (in this or
    another process) commits: it holds the folder's commit lock shared while it reads files, and never takes
    the writer lock, so that it never keeps a writer from opening the folder. The episodes are those committed
    when it was opened; their frames, read later, are the same in every newer commit (commits only append).
    It creates nothing: a path that holds no dataset raises :class:`~dexshare.errors.DatasetNotFoundError`.

    Opening finishes a commit whose writer was killed after its commit point, and deletes the temp files of
    writers that are no longer running (:attr:`recovery` says what was done); a live writer's files are left
    alone. A file that is missing, truncated or not in its format, or a ``meta/info.json`` that lacks a field,
    has one of the wrong type or disagrees with the data, raises a
    :class:`~dexshare.errors.DatasetCorruptError` naming the file and what is expected.

    Attributes:
        fps, robot_type, features (per-frame, index columns included), tasks, episodes (:class:`EpisodeInfo`),
        videos (lerobot's camera streams under ``videos/``: name -> (height, width, channels); not decoded here).

    """

    def __init__(self, root: str | Path, *, _recover: bool = True) -> None:
        require("pyarrow", extra="datasets")
        self.root = Path(root)
        self.recovery = _atomic.Recovery()
        _read_info(self.root)  # DatasetNotFoundError before anything else
        check_pending = _recover
        for _ in range(8):
            with _atomic.reading(self.root) as locked:
                recover = check_pending and _atomic.pending(self.root)
                if not recover:
                    self._load()
            if recover:
                self.recovery = _atomic.recover_as_reader(self.root)
                check_pending = False
                continue
            if locked or not (self.root / _atomic.COMMIT_LOCK_NAME).exists():
                return
            # A writer opened the folder while it was read unlocked: read it again, under the lock.
        raise DatasetCorruptError(str(self.root), "its lock files keep appearing and vanishing")

    def _load(self) -> None:
        root = str(self.root)
        info = _read_info(self.root)
        self.info = info
        self.fps = int(info["fps"])
        self.robot_type: str | None = info.get("robot_type")
        self.features = _features_from_info(info)
        self.videos = _videos_from_info(info)
        n_ep, n_fr = int(info["total_episodes"]), int(info["total_frames"])
        self.tasks: tuple[str, ...] = _read_tasks(self.root, info)
        self.stats = _read_stats(self.root)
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
        table = _read_episode_rows(self.root, lambda c: not c.startswith("stats/"))
        rows = [] if table is None else table.to_pylist()
        if len(rows) != n_ep:
            raise DatasetCorruptError(root, f"info.json says {n_ep} episodes, meta/episodes holds {len(rows)}")
        self._rows = rows
        episodes = []
        start = 0
        for i, r in enumerate(rows):
            missing_cols = [c for c in cols if c not in r or r[c] is None]
            if missing_cols:
                raise DatasetCorruptError(root, f"meta/episodes row {i} lacks {missing_cols}")
            if r["episode_index"] != i or r["dataset_from_index"] != start:
                raise DatasetCorruptError(root, f"episode row {i} is out of order (index {r['episode_index']})")
            start = r["dataset_to_index"]
            if start - r["dataset_from_index"] != r["length"]:
                raise DatasetCorruptError(root, f"episode {i}: length disagrees with its index range")
            path = fmt.DATA_PATH.format(chunk_index=r["data/chunk_index"], file_index=r["data/file_index"])
            try:
                extra = json.loads(r["extra"]) if r.get("extra") else {}
            except ValueError:
                raise DatasetCorruptError(root, f"episode {i}: its extra column is not JSON") from None
            task = r["tasks"][0] if r["tasks"] else ""
            if self.tasks and task not in self.tasks:
                raise DatasetCorruptError(root, f"episode {i} names task {task!r}, which meta/tasks.parquet lacks")
            episodes.append(
                EpisodeInfo(
                    index=i,
                    length=int(r["length"]),
                    task=task,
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
        # Data files: each holds a contiguous run of episodes; check their row counts and columns (footers only).
        self._file_start: dict[str, int] = {}
        per_file: dict[str, int] = {}
        for e in episodes:
            self._file_start.setdefault(e.data_file, e.from_index)
            per_file[e.data_file] = per_file.get(e.data_file, 0) + e.length
        for rel, count in per_file.items():
            meta = read_parquet_metadata(self.root, rel)
            if meta.num_rows != count:
                raise DatasetCorruptError(root, f"{rel} holds {meta.num_rows} frames, its episodes {count}")
            check_data_schema(self.root, rel, meta.schema.to_arrow_schema(), self.features)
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
        import pyarrow as pa

        if self._cache is not None and self._cache[0] == rel:
            return self._cache[1]
        with _atomic.reading(self.root):
            table = read_parquet(self.root, rel)
        arrays = {}
        for name, feat in self.features.items():
            if name not in table.column_names:
                raise DatasetCorruptError(str(self.root), f"{rel} lacks column {name!r}")
            try:
                col = table.column(name).combine_chunks()
                if feat.shape == (1,):
                    arrays[name] = col.to_numpy(zero_copy_only=False)
                else:
                    arrays[name] = col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), feat.shape[0])
            except (ValueError, TypeError, pa.ArrowException) as exc:
                raise DatasetInfoError(
                    str(self.root), f"features[{name!r}].shape", list(feat.shape), f"the shape {rel} stores ({exc})"
                ) from None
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
        round_index: int | Iterable[int] | None = None,
    ) -> list[int]:
        """Indices of the episodes matching every given criterion (``round_index`` a round or a set of rounds)."""
        if mode is not None and mode not in fmt.EPISODE_MODES:
            raise UnknownChoiceError("episode mode", mode, fmt.EPISODE_MODES)
        if round_index is None:
            rounds = None
        elif isinstance(round_index, (int, np.integer)):
            rounds = {int(round_index)}
        else:
            rounds = set(round_index)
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
        with _atomic.reading(self.root):
            table = _read_episode_rows(self.root)
        row = table.slice(e.index, 1).to_pylist()[0]
        out: dict[str, dict[str, np.ndarray]] = {}
        for key, value in row.items():
            if key.startswith("stats/") and value is not None:
                _, name, stat = key.split("/")
                out.setdefault(name, {})[stat] = np.asarray(value)
        return out
