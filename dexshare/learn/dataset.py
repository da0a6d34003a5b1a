"""Teleoperation datasets in the LeRobot v3.0 layout: :class:`DatasetWriter` and :class:`DexshareDataset`.

The writer buffers one episode's frames in memory and commits the whole episode atomically in
:meth:`DatasetWriter.end_episode` (see :mod:`dexshare.learn._atomic`): a process killed at any moment loses at
most the episode it was recording, and the folder stays a valid LeRobot v3.0 dataset that the reader, the
writer (appending) and ``lerobot.datasets.lerobot_dataset.LeRobotDataset`` load.

Files. Episodes are appended to the current ``data/chunk-XXX/file-YYY.parquet`` (the file is rewritten in
full to a temp file and renamed over the old one) until it passes ``data_files_size_mb``; the next episode
starts ``file-(YYY+1)`` (and a new chunk folder after ``chunks_size`` files), as v3.0 allows. The first file
is always ``data/chunk-000/file-000.parquet``. ``meta/episodes/...`` rolls over the same way. The cost of a
commit is bounded by the file size limit, not by the dataset size.

Per episode (``meta/episodes``) besides lerobot's columns: ``success`` (bool), ``mode`` ("human" alone or
"shared" control), ``operator`` (str), ``round`` (int), ``missing/<feature>`` (frames whose nullable feature
was None, stored as NaN and left out of the statistics) and ``extra`` (a JSON object of user values).
"""

from __future__ import annotations

import bisect
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from dexshare.errors import (
    DatasetCorruptError,
    DatasetError,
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
from dexshare.learn import _atomic
from dexshare.learn import lerobot_format as fmt
from dexshare.learn.lerobot_format import Feature

__all__ = ["DatasetWriter", "DexshareDataset", "EpisodeInfo", "Feature", "dexshare_features"]

dexshare_features = fmt.dexshare_features

FeatureSpec = Feature | tuple[tuple[int, ...], str] | tuple[int, ...]


@dataclass(frozen=True)
class EpisodeInfo:
    """One committed episode (a row of ``meta/episodes``).

    ``success``, ``mode``, ``operator`` and ``round`` are None for an episode recorded by another tool (for
    example appended by lerobot's own writer), which does not store them.
    """

    index: int
    length: int
    task: str
    success: bool | None
    mode: str | None
    operator: str | None
    round: int | None
    from_index: int
    to_index: int
    data_file: str
    missing: Mapping[str, int] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)


def _as_feature(name: str, spec: FeatureSpec) -> Feature:
    if isinstance(spec, Feature):
        return spec
    if isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[0], tuple) and isinstance(spec[1], str):
        return Feature(spec[0], spec[1])
    if isinstance(spec, tuple) and all(isinstance(n, int) for n in spec):
        return Feature(tuple(int(n) for n in spec if isinstance(n, int)))
    raise InvalidFieldError(f"features[{name!r}]", spec, "a Feature, a shape tuple, or (shape, dtype)")


def _kwarg_names(name: str) -> list[str]:
    """Keyword spellings of a feature name in :meth:`DatasetWriter.add_frame`."""
    names = [name, name.replace(".", "_")]
    if name.startswith("observation."):
        short = name[len("observation.") :]
        names += [short, short.replace(".", "_")]
    return names


def _schema(features: Mapping[str, Feature]) -> Any:
    import pyarrow as pa

    hf = {"info": {"features": {n: fmt.hf_feature(f) for n, f in features.items()}}}
    return pa.schema(
        [pa.field(n, fmt.arrow_type(f)) for n, f in features.items()],
        metadata={b"huggingface": json.dumps(hf).encode()},
    )


def _episodes_schema(features: Mapping[str, Feature], nullable: Sequence[str]) -> Any:
    import pyarrow as pa

    fields = [
        pa.field("episode_index", pa.int64()),
        pa.field("tasks", pa.list_(pa.string())),
        pa.field("length", pa.int64()),
        pa.field("data/chunk_index", pa.int64()),
        pa.field("data/file_index", pa.int64()),
        pa.field("dataset_from_index", pa.int64()),
        pa.field("dataset_to_index", pa.int64()),
        pa.field("meta/episodes/chunk_index", pa.int64()),
        pa.field("meta/episodes/file_index", pa.int64()),
    ]
    for name in features:
        for key in fmt.STAT_KEYS:
            fields.append(pa.field(f"stats/{name}/{key}", pa.list_(pa.int64() if key == "count" else pa.float64())))
    fields += [
        pa.field("success", pa.bool_()),
        pa.field("mode", pa.string()),
        pa.field("operator", pa.string()),
        pa.field("round", pa.int64()),
    ]
    fields += [pa.field(f"missing/{n}", pa.int64()) for n in nullable]
    fields.append(pa.field("extra", pa.string()))
    return pa.schema(fields)


def _tasks_table(tasks: Sequence[str]) -> Any:
    """``meta/tasks.parquet``: column task_index, the task string as the pandas index (what lerobot reads)."""
    import pyarrow as pa

    pandas_meta: dict[str, Any] = {
        "index_columns": ["task"],
        "column_indexes": [
            {"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object", "metadata": None}
        ],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
        ],
        "creator": {"library": "dexshare", "version": "0.1.0"},
        "pandas_version": "2.2.3",
    }
    schema = pa.schema(
        [pa.field("task_index", pa.int64()), pa.field("task", pa.string())],
        metadata={b"pandas": json.dumps(pandas_meta).encode()},
    )
    return pa.table({"task_index": list(range(len(tasks))), "task": list(tasks)}, schema=schema)


def _write_parquet(table: Any) -> Any:
    import pyarrow.parquet as pq

    def write(path: Path) -> None:
        pq.write_table(table, path, compression="snappy")

    return write


def _read_info(root: Path) -> dict[str, Any]:
    path = root / fmt.INFO_PATH
    if not path.is_file():
        raise DatasetNotFoundError(str(root))
    try:
        info = json.loads(path.read_text())
    except ValueError as exc:
        raise DatasetCorruptError(str(root), f"meta/info.json is not valid JSON ({exc})") from None
    version = info.get("codebase_version")
    if version != fmt.CODEBASE_VERSION:
        raise UnknownChoiceError("dataset codebase_version", version, [fmt.CODEBASE_VERSION])
    return info


def _nullable_from_info(info: Mapping[str, Any]) -> list[str]:
    return list(info.get("dexshare", {}).get("nullable", []))


def _features_from_info(info: Mapping[str, Any]) -> dict[str, Feature]:
    nullable = set(_nullable_from_info(info))
    return {n: fmt.feature_from_info(n, e, nullable=n in nullable) for n, e in info["features"].items()}


def _read_episode_rows(root: Path, columns: Sequence[str] | None = None) -> Any:
    """All rows of meta/episodes (every chunk and file, in order) as one arrow table, or None."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    paths = sorted((root / fmt.EPISODES_DIR).glob("*/*.parquet"))
    if not paths:
        return None
    tables = [pq.read_table(p, columns=list(columns) if columns else None) for p in paths]
    return pa.concat_tables(tables, promote_options="permissive")


def _mb(path: Path) -> float:
    return path.stat().st_size / 2**20 if path.exists() else 0.0


def _same_schema(path: Path, schema: Any) -> bool:
    """Whether the parquet file at ``path`` (if any) has ``schema``'s columns and types.

    A file written by another tool (lerobot appending) may not; the next episode then starts a new file.
    """
    import pyarrow.parquet as pq

    return not path.exists() or pq.read_schema(path).remove_metadata().equals(schema.remove_metadata())


def _next_file(chunk: int, file: int, chunks_size: int) -> tuple[int, int]:
    return (chunk + 1, 0) if file == chunks_size - 1 else (chunk, file + 1)


class DatasetWriter:
    """Record teleoperation episodes into a LeRobot v3.0 dataset folder, one atomic commit per episode.

    Args:
        root: the dataset folder. A new folder (or an empty one) starts a dataset; an existing dataset is
            appended to (``fps``, ``features`` and ``robot_type`` may then be omitted; if given they must match).
        fps: control rate [Hz]; frame timestamps default to ``frame_index / fps``.
        features: per-frame features, ``{name: Feature | shape | (shape, dtype)}``, e.g.
            :func:`dexshare_features` (the index columns timestamp, frame_index, episode_index, index and
            task_index are added; they may not be given).
        robot_type: the robot's name (``info.json`` ``robot_type``).
        data_files_size_mb: a data or episodes file rolls over to the next one past this size [MiB].
        chunks_size: files per chunk folder.

    Only one writer may hold a folder (:class:`~dexshare.errors.DatasetLockedError` otherwise). Opening runs
    crash recovery; what it did is :attr:`recovery`.

    """

    def __init__(
        self,
        root: str | Path,
        *,
        fps: int | None = None,
        features: Mapping[str, FeatureSpec] | None = None,
        robot_type: str | None = None,
        data_files_size_mb: int = fmt.DEFAULT_DATA_FILE_SIZE_MB,
        chunks_size: int = fmt.DEFAULT_CHUNK_SIZE,
    ) -> None:
        self.root = Path(root)
        if fps is not None and (isinstance(fps, bool) or not isinstance(fps, int) or fps < 1):
            raise InvalidFieldError("fps", fps, "a positive integer [Hz]")
        if not isinstance(data_files_size_mb, int) or data_files_size_mb < 1:
            raise InvalidFieldError("data_files_size_mb", data_files_size_mb, "a positive integer [MiB]")
        if not isinstance(chunks_size, int) or chunks_size < 1:
            raise InvalidFieldError("chunks_size", chunks_size, "a positive integer")
        given = None
        if features is not None:
            given = {n: _as_feature(n, s) for n, s in features.items()}
            reserved = [n for n in given if n in fmt.INDEX_FEATURES]
            if reserved:
                raise InvalidFieldError("features", reserved, "no index column (" + ", ".join(fmt.INDEX_FEATURES) + ")")
            bad = [n for n in given if not n or "/" in n]
            if bad:
                raise InvalidFieldError("features", bad, "names without '/'")
            if not given:
                raise InvalidFieldError("features", features, "at least one feature")
        self._lock = _atomic.DatasetLock(self.root)
        if self.root.exists() and not self.root.is_dir():
            raise DatasetError(f"{self.root} exists and is not a folder")
        self._lock.acquire()
        try:
            self.recovery = _atomic.recover(self.root)
            if (self.root / fmt.INFO_PATH).exists():
                self._open_existing(fps, given, robot_type)
            else:
                self._create(fps, given, robot_type, data_files_size_mb, chunks_size)
        except BaseException:
            self._lock.release()
            raise
        self._buffer: list[dict[str, np.ndarray | None]] = []
        self._timestamps: list[float] = []
        self._closed = False
        # Test hooks: called after each staged file / right after the commit point.
        self._on_stage: Any = None
        self._before_apply: Any = None

    # ------------------------------------------------------------------------------------------- opening
    def _create(
        self,
        fps: int | None,
        features: dict[str, Feature] | None,
        robot_type: str | None,
        size_mb: int,
        chunks_size: int,
    ) -> None:
        others = [p.name for p in self.root.iterdir() if p.name != _atomic.LOCK_NAME]
        if others:
            raise DatasetNotFoundError(
                str(self.root), hint=f"the folder is not empty ({', '.join(sorted(others)[:5])}); use an empty one"
            )
        if fps is None or features is None:
            raise DatasetNotFoundError(str(self.root), hint="give fps= and features= to create a new dataset")
        self.fps = fps
        self.features = dict(features)
        self.robot_type = robot_type
        self.chunks_size = chunks_size
        self.data_files_size_mb = size_mb
        self.tasks: list[str] = []
        self.total_episodes = 0
        self.total_frames = 0
        self._stats: dict[str, dict[str, np.ndarray]] = {}
        self._last: dict[str, int] | None = None
        info = self._info()
        token = _atomic.new_token()
        tmp = _atomic.stage_bytes(self.root / fmt.INFO_PATH, json.dumps(info, indent=4).encode(), token)
        _atomic.commit(self.root, [(tmp, self.root / fmt.INFO_PATH)])

    def _open_existing(self, fps: int | None, features: dict[str, Feature] | None, robot_type: str | None) -> None:
        info = _read_info(self.root)
        self.fps = int(info["fps"])
        self.robot_type = info.get("robot_type")
        self.chunks_size = int(info["chunks_size"])
        self.data_files_size_mb = int(info["data_files_size_in_mb"])
        all_feats = _features_from_info(info)
        self.features = {n: f for n, f in all_feats.items() if n not in fmt.INDEX_FEATURES}
        root = str(self.root)
        if fps is not None and fps != self.fps:
            raise DatasetMismatchError(root, "fps", self.fps, fps)
        if robot_type is not None and robot_type != self.robot_type:
            raise DatasetMismatchError(root, "robot_type", self.robot_type, robot_type)
        if features is not None:
            have = {n: (f.dtype, f.shape) for n, f in self.features.items()}
            want = {n: (f.dtype, f.shape) for n, f in features.items()}
            if have != want:
                raise DatasetMismatchError(root, "features", have, want)
            self.features = dict(features)  # the caller's names / input shapes for add_frame
        ds = DexshareDataset(self.root, _recover=False)
        self.tasks = list(ds.tasks)
        self.total_episodes = ds.num_episodes
        self.total_frames = ds.num_frames
        self._stats = ds.stats
        self._last = ds._last_file_indices()

    def _info(self) -> dict[str, Any]:
        info = fmt.info_dict(
            fps=self.fps,
            features={**self.features, **fmt.index_features()},
            robot_type=self.robot_type,
            chunks_size=self.chunks_size,
            data_files_size_mb=self.data_files_size_mb,
            total_episodes=self.total_episodes,
            total_frames=self.total_frames,
            total_tasks=len(self.tasks),
        )
        info["dexshare"] = {"nullable": [n for n, f in self.features.items() if f.nullable]}
        return info

    # --------------------------------------------------------------------------------------------- frames
    @property
    def frames_in_episode(self) -> int:
        """Frames buffered for the episode being recorded."""
        return len(self._buffer)

    def add_frame(
        self, frame: Mapping[str, Any] | None = None, /, *, timestamp: float | None = None, **values: Any
    ) -> int:
        """Buffer one frame of the current episode; return its frame index.

        Values come as a mapping ``{feature name: value}`` or as keywords, where a feature name's dots may be
        underscores and ``observation.`` may be left out (``observation_state=``, ``action_human=``,
        ``hand_keypoints=``). ``timestamp`` [s] defaults to ``frame_index / fps`` and must increase.
        """
        if self._closed:
            raise EpisodeStateError("the writer is closed")
        given: dict[str, Any] = dict(frame or {})
        spelling = {k: n for n in self.features for k in _kwarg_names(n)}
        for key, value in values.items():
            if key not in spelling:
                raise UnknownFeatureError(key, sorted(spelling))
            given[spelling[key]] = value
        for key in given:
            if key not in self.features:
                raise UnknownFeatureError(key, sorted(self.features))
        row: dict[str, np.ndarray | None] = {}
        for name, feat in self.features.items():
            if name not in given:
                if feat.nullable:
                    row[name] = None
                    continue
                raise MissingFeatureError(name, [n for n, f in self.features.items() if not f.nullable])
            row[name] = self._check_value(name, feat, given[name])
        t = len(self._buffer) / self.fps if timestamp is None else timestamp
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not math.isfinite(t):
            raise InvalidFrameError("timestamp", timestamp, "a finite number [s]")
        if self._timestamps and t <= self._timestamps[-1]:
            raise InvalidFrameError("timestamp", t, f"a time after the previous frame's {self._timestamps[-1]} s")
        self._buffer.append(row)
        self._timestamps.append(float(t))
        return len(self._buffer) - 1

    @staticmethod
    def _check_value(name: str, feat: Feature, value: Any) -> np.ndarray | None:
        if value is None:
            if feat.nullable:
                return None
            raise InvalidFrameError(name, None, f"an array of shape {feat.shape} (this feature is not nullable)")
        try:
            arr = np.asarray(value, dtype=np.float64 if feat.dtype != "int64" else None)
        except (TypeError, ValueError):
            raise InvalidFrameError(name, type(value).__name__, f"a numeric array of shape {feat.shape}") from None
        shapes = [feat.shape] + ([feat.input_shape] if feat.input_shape else [])
        if feat.shape == (1,):
            shapes.append(())
        if arr.shape not in shapes:
            raise InvalidFrameError(name, f"shape {arr.shape}", "shape " + " or ".join(str(s) for s in shapes))
        if feat.dtype == "int64":
            if not np.issubdtype(arr.dtype, np.integer):
                raise InvalidFrameError(name, f"dtype {arr.dtype}", "integers (feature dtype int64)")
        elif not np.isfinite(arr).all():
            raise InvalidFrameError(name, "non-finite values", "finite numbers (give None for a missing value)")
        return arr.reshape(feat.shape).astype(feat.dtype)

    def discard_episode(self) -> int:
        """Drop the frames buffered for the current episode; return how many were dropped."""
        n = len(self._buffer)
        self._buffer.clear()
        self._timestamps.clear()
        return n

    # ----------------------------------------------------------------------------------------------- commit
    def end_episode(
        self,
        *,
        task: str,
        success: bool,
        mode: str,
        operator: str,
        round: int = 0,
        extra: Mapping[str, Any] | None = None,
    ) -> EpisodeInfo:
        """Commit the buffered frames as one episode, atomically; return its :class:`EpisodeInfo`.

        Args:
            task: the task description (a LeRobot task string).
            success: whether the episode reached the task's goal.
            mode: ``"human"`` (the operator alone, γ = 0) or ``"shared"`` (the agent shared control).
            operator: the operator's name.
            round: the joint-learning round the episode was collected in.
            extra: JSON-serialisable values stored with the episode (``extra`` column).

        """
        if self._closed:
            raise EpisodeStateError("the writer is closed")
        if not self._buffer:
            raise EpisodeStateError("end_episode() with no frames: add_frame() first (or discard_episode())")
        if not isinstance(task, str) or not task:
            raise InvalidFieldError("task", task, "a non-empty task description")
        if not isinstance(success, (bool, np.bool_)):
            raise InvalidFieldError("success", success, "true or false")
        if mode not in fmt.EPISODE_MODES:
            raise UnknownChoiceError("episode mode", mode, fmt.EPISODE_MODES)
        if not isinstance(operator, str) or not operator:
            raise InvalidFieldError("operator", operator, "a non-empty operator name")
        if isinstance(round, bool) or not isinstance(round, (int, np.integer)) or round < 0:
            raise InvalidFieldError("round", round, "a non-negative integer")
        try:
            extra_json = json.dumps(dict(extra or {}), sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise InvalidFieldError("extra", extra, f"a JSON-serialisable mapping ({exc})") from None
        record = self._commit(task, bool(success), mode, operator, int(round), extra_json)
        self.discard_episode()
        return record

    def _commit(self, task: str, success: bool, mode: str, operator: str, rnd: int, extra_json: str) -> EpisodeInfo:
        import pyarrow as pa
        import pyarrow.parquet as pq

        n = len(self._buffer)
        ep = self.total_episodes
        new_task = task not in self.tasks
        tasks = [*self.tasks, task] if new_task else self.tasks
        task_index = tasks.index(task)
        cols: dict[str, np.ndarray] = {}
        missing: dict[str, int] = {}
        for name, feat in self.features.items():
            rows = [r[name] for r in self._buffer]
            missing_rows = sum(v is None for v in rows)
            if feat.nullable:
                missing[name] = missing_rows
            nan = np.full(feat.shape, np.nan, dtype=feat.dtype)
            cols[name] = np.stack([nan if v is None else v for v in rows])
        cols["timestamp"] = np.asarray(self._timestamps, dtype=np.float32)
        cols["frame_index"] = np.arange(n, dtype=np.int64)
        cols["episode_index"] = np.full(n, ep, dtype=np.int64)
        cols["index"] = np.arange(self.total_frames, self.total_frames + n, dtype=np.int64)
        cols["task_index"] = np.full(n, task_index, dtype=np.int64)
        all_feats = {**self.features, **fmt.index_features()}

        schema = _schema(all_feats)
        arrays = []
        for name, feat in all_feats.items():
            values = cols[name]
            if feat.shape == (1,):
                arrays.append(pa.array(values.reshape(n), type=fmt.arrow_type(feat)))
            else:
                flat = pa.array(values.reshape(-1), type=fmt.arrow_type(feat).value_type)
                arrays.append(pa.FixedSizeListArray.from_arrays(flat, feat.shape[0]))
        new_data = pa.Table.from_arrays(arrays, schema=schema)

        ep_stats = {name: fmt.feature_stats(cols[name]) for name in all_feats}

        # Which files this episode goes to.
        if self._last is None:
            d_chunk, d_file, e_chunk, e_file = 0, 0, 0, 0
        else:
            d_chunk, d_file = self._last["data_chunk"], self._last["data_file"]
            e_chunk, e_file = self._last["ep_chunk"], self._last["ep_file"]
        data_path = self.root / fmt.DATA_PATH.format(chunk_index=d_chunk, file_index=d_file)
        if self._last is not None and (
            _mb(data_path) + new_data.nbytes / 2**20 > self.data_files_size_mb or not _same_schema(data_path, schema)
        ):
            d_chunk, d_file = _next_file(d_chunk, d_file, self.chunks_size)
            data_path = self.root / fmt.DATA_PATH.format(chunk_index=d_chunk, file_index=d_file)
        if data_path.exists():
            old = pq.read_table(data_path).replace_schema_metadata(schema.metadata)
            data_table = pa.concat_tables([old, new_data])
        else:
            data_table = new_data

        nullable = [nm for nm, f in self.features.items() if f.nullable]
        ep_schema = _episodes_schema(all_feats, nullable)
        ep_path = self.root / fmt.EPISODES_PATH.format(chunk_index=e_chunk, file_index=e_file)
        row: dict[str, Any] = {
            "episode_index": ep,
            "tasks": [task],
            "length": n,
            "data/chunk_index": d_chunk,
            "data/file_index": d_file,
            "dataset_from_index": self.total_frames,
            "dataset_to_index": self.total_frames + n,
            "meta/episodes/chunk_index": e_chunk,
            "meta/episodes/file_index": e_file,
        }
        for name in all_feats:
            s = ep_stats[name]
            for key in fmt.STAT_KEYS:
                row[f"stats/{name}/{key}"] = None if s is None else np.asarray(s[key]).reshape(-1).tolist()
        row.update(success=success, mode=mode, operator=operator, round=rnd, extra=extra_json)
        for nm in nullable:
            row[f"missing/{nm}"] = missing[nm]
        new_row = pa.Table.from_pylist([row], schema=ep_schema)
        if self._last is not None and (
            _mb(ep_path) + new_row.nbytes / 2**20 > self.data_files_size_mb or not _same_schema(ep_path, ep_schema)
        ):
            e_chunk, e_file = _next_file(e_chunk, e_file, self.chunks_size)
            ep_path = self.root / fmt.EPISODES_PATH.format(chunk_index=e_chunk, file_index=e_file)
            row["meta/episodes/chunk_index"], row["meta/episodes/file_index"] = e_chunk, e_file
            new_row = pa.Table.from_pylist([row], schema=ep_schema)
        ep_table = pa.concat_tables([pq.read_table(ep_path), new_row]) if ep_path.exists() else new_row

        stats = dict(self._stats)
        for name, s in ep_stats.items():
            if s is not None:
                stats[name] = fmt.aggregate_stats([stats[name], s]) if name in stats else s

        # Stage every new file version, then commit them together.
        old_state = (self.total_episodes, self.total_frames, self.tasks)
        self.total_episodes, self.total_frames, self.tasks = ep + 1, self.total_frames + n, tasks
        info = self._info()
        self.total_episodes, self.total_frames, self.tasks = old_state
        token = _atomic.new_token()
        staged: list[tuple[Path, Path]] = []
        plan: list[tuple[Path, Any]] = [(data_path, _write_parquet(data_table)), (ep_path, _write_parquet(ep_table))]
        if new_task:
            plan.append((self.root / fmt.TASKS_PATH, _write_parquet(_tasks_table(tasks))))
        stats_bytes = json.dumps(fmt.stats_to_json(stats), indent=4).encode()
        plan.append((self.root / fmt.STATS_PATH, lambda p: p.write_bytes(stats_bytes)))
        info_bytes = json.dumps(info, indent=4).encode()
        plan.append((self.root / fmt.INFO_PATH, lambda p: p.write_bytes(info_bytes)))
        for target, write in plan:
            staged.append((_atomic.stage(target, write, token), target))
            if self._on_stage is not None:
                self._on_stage(target)
        _atomic.commit(self.root, staged, before_apply=self._before_apply)

        self.total_episodes, self.total_frames, self.tasks = ep + 1, self.total_frames + n, tasks
        self._stats = stats
        self._last = {"data_chunk": d_chunk, "data_file": d_file, "ep_chunk": e_chunk, "ep_file": e_file}
        return EpisodeInfo(
            index=ep,
            length=n,
            task=task,
            success=success,
            mode=mode,
            operator=operator,
            round=rnd,
            from_index=row["dataset_from_index"],
            to_index=row["dataset_to_index"],
            data_file=str(data_path.relative_to(self.root)),
            missing=missing,
            extra=json.loads(extra_json),
        )

    # ------------------------------------------------------------------------------------------------ close
    def close(self, *, discard: bool = False) -> None:
        """Release the folder. An episode still being recorded raises, unless ``discard=True`` drops it."""
        if self._closed:
            return
        if self._buffer and not discard:
            raise EpisodeStateError(
                f"close() with {len(self._buffer)} uncommitted frames: end_episode() or close(discard=True)"
            )
        self.discard_episode()
        self._closed = True
        self._lock.release()

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close(discard=exc_type is not None)

    def __del__(self) -> None:
        lock = getattr(self, "_lock", None)
        if lock is not None:
            lock.release()


class DexshareDataset:
    """Read a LeRobot v3.0 dataset folder (written by :class:`DatasetWriter`, or by lerobot without videos).

    Opening recovers from an interrupted commit when no writer holds the folder (:attr:`recovery` says what
    was done); with a writer active it reads the last committed state and ignores the writer's temp files.

    Attributes:
        fps, robot_type, features (per-frame, index columns included), tasks, episodes (:class:`EpisodeInfo`).

    """

    def __init__(self, root: str | Path, *, _recover: bool = True) -> None:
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
