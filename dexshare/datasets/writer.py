"""The LeRobot v3.0 dataset writer: :class:`DatasetWriter`.

Read back with :class:`~dexshare.datasets.reader.DexshareDataset`.

The writer buffers one episode's frames in memory and commits the whole episode atomically in
:meth:`DatasetWriter.end_episode` (see :mod:`dexshare.datasets._atomic`): a process killed at any moment loses at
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

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from dexshare.datasets import _atomic
from dexshare.datasets import lerobot_format as fmt
from dexshare.datasets._files import (
    EpisodeInfo,
    FeatureSpec,
    _as_feature,
    _episodes_schema,
    _features_from_info,
    _kwarg_names,
    _mb,
    _next_file,
    _read_info,
    _same_schema,
    _schema,
    _tasks_table,
    _write_parquet,
    read_parquet,
)
from dexshare.datasets.lerobot_format import Feature
from dexshare.datasets.reader import DexshareDataset
from dexshare.errors import (
    DatasetError,
    DatasetFileError,
    DatasetLockedError,
    DatasetMismatchError,
    DatasetNotFoundError,
    EpisodeStateError,
    InvalidFieldError,
    InvalidFrameError,
    MissingFeatureError,
    UnknownChoiceError,
    UnknownFeatureError,
)
from dexshare.extras import require

__all__ = ["DatasetWriter", "check_writable"]

check_writable = _atomic.check_writable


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

    Only one writer may hold a folder (:class:`~dexshare.errors.DatasetLockedError` otherwise); readers never
    block it from opening. Opening runs crash recovery; what it did is :attr:`recovery`. A process killed while
    creating a dataset leaves a folder that the next writer creates it in (see :mod:`dexshare.datasets._atomic`).
    Everything is checked before any file is written: the arguments, and that the folder (or the folder it is
    to be created in) is writable (:class:`~dexshare.errors.DatasetPermissionError`).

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
        require("pyarrow", extra="datasets")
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
        self._commit_lock: _atomic.CommitLock | None = None
        self._failed: str | None = None
        if self.root.exists() and not self.root.is_dir():
            raise DatasetError(f"{self.root} exists and is not a folder; give a folder path")
        for _ in range(3):
            try:
                self._open(fps, given, robot_type, data_files_size_mb, chunks_size)
                break
            except _atomic.CreationRaceError:
                continue  # another writer created the folder first: open it (and find its lock held)
        else:
            raise DatasetLockedError(str(self.root), "other writers keep creating it")
        self._buffer: list[dict[str, np.ndarray | None]] = []
        self._timestamps: list[float] = []
        self._closed = False
        # Test hooks: called after each staged file / right after the commit point.
        self._on_stage: Any = None
        self._before_apply: Any = None

    # ------------------------------------------------------------------------------------------- opening
    def _open(
        self,
        fps: int | None,
        features: dict[str, Feature] | None,
        robot_type: str | None,
        size_mb: int,
        chunks_size: int,
    ) -> None:
        """Open the dataset at root, or create it; holds the writer lock on success."""
        info_path = self.root / fmt.INFO_PATH
        if not info_path.exists() and self.root.is_dir():
            remnants = _atomic.creation_remnants(self.root)
            if remnants is None:
                others = [p.name for p in self.root.iterdir() if p.name not in _atomic.LOCK_NAMES]
                raise DatasetNotFoundError(
                    str(self.root),
                    hint=f"the folder is not empty ({', '.join(sorted(others)[:5])}); use an empty or a new folder",
                )
            journal = (self.root / _atomic.JOURNAL).exists()
            if (fps is None or features is None) and not journal:  # nothing to open: touch nothing
                raise DatasetNotFoundError(str(self.root), hint="give fps= and features= to create a new dataset")
            if remnants:  # an interrupted creation (or an empty dataset-to-be)
                self._lock.acquire()
                try:
                    lock = _atomic.CommitLock(self.root)
                    try:
                        with lock.exclusive():
                            _atomic.recover(self.root)
                    finally:
                        lock.close()
                    if not info_path.exists():
                        _atomic.remove_remnants(_atomic.creation_remnants(self.root) or [])
                finally:
                    self._lock.release()
        if info_path.exists():
            self._lock.acquire()
            try:
                self._commit_lock = _atomic.CommitLock(self.root)
                self.recovery = _atomic.Recovery()
                if (self.root / _atomic.JOURNAL).exists() or _atomic.temp_files(self.root):
                    with self._commit_lock.exclusive():  # no other writer lives: every temp file is garbage
                        self.recovery = _atomic.recover(self.root)
                self._open_existing(fps, features, robot_type)
            except BaseException:
                self._release()
                raise
            return
        if fps is None or features is None:
            raise DatasetNotFoundError(str(self.root), hint="give fps= and features= to create a new dataset")
        self._init_new(fps, features, robot_type, size_mb, chunks_size)
        info = json.dumps(self._info(), indent=4).encode()

        def populate(folder: Path) -> None:
            (folder / "meta").mkdir(exist_ok=True)
            token = _atomic.new_token()
            _atomic.stage_bytes(folder / fmt.INFO_PATH, info, token)
            os.replace(_atomic.temp_path(folder / fmt.INFO_PATH, token), folder / fmt.INFO_PATH)

        target = self.root.resolve() if self.root.is_symlink() else self.root  # keep a link, fill its folder
        self._lock = _atomic.create_folder(target, populate)
        try:
            self._commit_lock = _atomic.CommitLock(self.root)
        except BaseException:
            self._release()
            raise
        self.recovery = _atomic.Recovery()

    def _init_new(
        self,
        fps: int,
        features: dict[str, Feature],
        robot_type: str | None,
        size_mb: int,
        chunks_size: int,
    ) -> None:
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

    def _open_existing(self, fps: int | None, features: dict[str, Feature] | None, robot_type: str | None) -> None:
        info = _read_info(self.root, writer=True)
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

    def _release(self) -> None:
        if self._commit_lock is not None:
            self._commit_lock.close()
            self._commit_lock = None
        self._lock.release()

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
        self._check_usable()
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
        if feat.bounds is not None and not ((arr >= feat.bounds[0]) & (arr <= feat.bounds[1])).all():
            lo, hi = feat.bounds
            shown = arr.tolist() if arr.size <= 4 else f"values in [{arr.min()}, {arr.max()}]"
            raise InvalidFrameError(name, shown, f"values in [{lo:g}, {hi:g}]")
        return arr.reshape(feat.shape).astype(feat.dtype)

    def _check_usable(self) -> None:
        if self._closed:
            raise EpisodeStateError("the writer is closed")
        if self._failed is not None:
            raise EpisodeStateError(
                f"an earlier commit of this writer failed after its commit point ({self._failed}); close it and "
                "open the folder again (that finishes the commit)"
            )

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
        round_index: int = 0,
        extra: Mapping[str, Any] | None = None,
    ) -> EpisodeInfo:
        """Commit the buffered frames as one episode, atomically; return its :class:`EpisodeInfo`.

        Args:
            task: the task description (a LeRobot task string).
            success: whether the episode reached the task's goal.
            mode: ``"human"`` (the operator alone, γ = 0) or ``"shared"`` (the agent shared control).
            operator: the operator's name.
            round_index: the joint-learning round the episode was collected in (stored as ``round``).
            extra: JSON-serialisable values stored with the episode (``extra`` column).

        """
        self._check_usable()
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
        if isinstance(round_index, bool) or not isinstance(round_index, (int, np.integer)) or round_index < 0:
            raise InvalidFieldError("round_index", round_index, "a non-negative integer")
        try:
            extra_json = json.dumps(dict(extra or {}), sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise InvalidFieldError("extra", extra, f"a JSON-serialisable mapping ({exc})") from None
        record = self._commit(task, bool(success), mode, operator, int(round_index), extra_json)
        self.discard_episode()
        return record

    def _commit(self, task: str, success: bool, mode: str, operator: str, rnd: int, extra_json: str) -> EpisodeInfo:
        import pyarrow as pa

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
            _mb(data_path) + new_data.nbytes / 2**20 > self.data_files_size_mb
            or not _same_schema(self.root, data_path, schema)
        ):
            d_chunk, d_file = _next_file(d_chunk, d_file, self.chunks_size)
            data_path = self.root / fmt.DATA_PATH.format(chunk_index=d_chunk, file_index=d_file)
        if data_path.exists():
            old = read_parquet(self.root, str(data_path.relative_to(self.root)))
            try:
                data_table = pa.concat_tables([old.replace_schema_metadata(schema.metadata), new_data])
            except pa.ArrowException as exc:
                raise DatasetFileError(
                    str(self.root), str(data_path.relative_to(self.root)), f"columns differ ({exc})", str(schema)
                ) from None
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
            _mb(ep_path) + new_row.nbytes / 2**20 > self.data_files_size_mb
            or not _same_schema(self.root, ep_path, ep_schema)
        ):
            e_chunk, e_file = _next_file(e_chunk, e_file, self.chunks_size)
            ep_path = self.root / fmt.EPISODES_PATH.format(chunk_index=e_chunk, file_index=e_file)
            row["meta/episodes/chunk_index"], row["meta/episodes/file_index"] = e_chunk, e_file
            new_row = pa.Table.from_pylist([row], schema=ep_schema)
        ep_table = new_row
        if ep_path.exists():
            old_rows = read_parquet(self.root, str(ep_path.relative_to(self.root)))
            try:
                ep_table = pa.concat_tables([old_rows, new_row])
            except pa.ArrowException as exc:
                raise DatasetFileError(
                    str(self.root), str(ep_path.relative_to(self.root)), f"columns differ ({exc})", str(ep_schema)
                ) from None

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
        if self._commit_lock is None:  # _open sets it; only a failed open leaves it unset
            raise EpisodeStateError("the writer did not open its folder")
        try:
            for target, write in plan:
                staged.append((_atomic.stage(target, write, token), target))
                if self._on_stage is not None:
                    self._on_stage(target)
            _atomic.commit(self.root, staged, self._commit_lock, before_apply=self._before_apply)
        except BaseException as exc:
            applied = bool(staged) and not any(tmp.exists() for tmp, _ in staged)
            if applied or (self.root / _atomic.JOURNAL).exists():  # committed: the next open finishes it
                self._failed = f"{type(exc).__name__}: {exc}"
            else:  # nothing committed: drop this commit's temp files, the writer stays usable
                for p in _atomic.temp_files(self.root):
                    if p.name.endswith(token):
                        p.unlink(missing_ok=True)
            raise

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
        self._release()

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
