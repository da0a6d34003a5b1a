"""The LeRobot v3.0 on-disk layout, written natively with pyarrow (no ``lerobot`` import).

A dataset folder holds::

    meta/info.json                               codebase_version "v3.0", fps, features, totals, path templates
    meta/stats.json                              per-feature min / max / mean / std / count / q01..q99
    meta/tasks.parquet                           task strings (the pandas index) -> task_index
    meta/episodes/chunk-XXX/file-YYY.parquet     one row per episode: index ranges, file indices, stats/..., ours
    data/chunk-XXX/file-YYY.parquet              one row per frame

This module holds the schema (features, arrow types, path templates) and the statistics, exactly as
lerobot 0.4.x computes and aggregates them (``lerobot/datasets/compute_stats.py``), except that per-episode
quantiles are exact (``numpy.quantile``) where lerobot approximates them with histograms. Dataset-level
quantiles are, as in lerobot, the count-weighted mean of the episode quantiles (an approximation, documented
in ``stats.json`` consumers' terms: use min/max/mean/std when exactness matters).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError

CODEBASE_VERSION = "v3.0"
DEFAULT_CHUNK_SIZE = 1000  # files per chunk folder (lerobot's default)
DEFAULT_DATA_FILE_SIZE_MB = 16  # a data file rolls over to the next past this size (lerobot's default is 100)
VIDEO_FILE_SIZE_MB = 200  # lerobot's default; this SDK writes no videos

INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_DIR = "meta/episodes"
DATA_DIR = "data"
CHUNK_FILE_PATTERN = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = DATA_DIR + "/" + CHUNK_FILE_PATTERN + ".parquet"
EPISODES_PATH = EPISODES_DIR + "/" + CHUNK_FILE_PATTERN + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE_PATTERN + ".mp4"

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f"q{round(q * 100):02d}" for q in QUANTILES)
STAT_KEYS = ("min", "max", "mean", "std", "count", *QUANTILE_KEYS)

DTYPES = ("float32", "float64", "int64")
INDEX_FEATURES = ("timestamp", "frame_index", "episode_index", "index", "task_index")

GAMMA_BOUNDS = (0.0, 1.0)  # the agent's share of control, the ``gamma`` feature

# Per-episode columns this SDK adds to meta/episodes (lerobot keeps unknown columns as they are).
EPISODE_MODES = ("human", "shared")


@dataclass(frozen=True)
class Feature:
    """One per-frame feature of a dataset.

    Args:
        shape: the stored shape of one frame's value, e.g. ``(22,)``; ``(1,)`` is stored as a scalar column.
        dtype: one of ``float32``, ``float64``, ``int64``.
        names: optional names of the entries of a 1-D feature (``len(names) == shape[0]``).
        input_shape: another shape :meth:`DatasetWriter.add_frame` accepts and flattens to ``shape`` (for
            hand keypoints: ``(21, 3)`` stored as ``(63,)``). Any other shape is rejected.
        nullable: a frame may give ``None``; it is stored as NaN, counted in the episode's
            ``missing/<feature>`` column and left out of the statistics. Float features only.
        bounds: the closed interval ``(low, high)`` every value must lie in (``gamma``: (0, 1)); None: any
            finite value.

    """

    shape: tuple[int, ...]
    dtype: str = "float32"
    names: tuple[str, ...] | None = None
    input_shape: tuple[int, ...] | None = None
    nullable: bool = False
    bounds: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        shape = tuple(self.shape)
        if not shape or any(not isinstance(n, int) or isinstance(n, bool) or n < 1 for n in shape):
            raise InvalidFieldError("shape", self.shape, "a non-empty tuple of positive integers")
        object.__setattr__(self, "shape", shape)
        if len(shape) > 1:
            raise InvalidFieldError("shape", self.shape, "a 1-D shape (n,); flatten with input_shape=(...)")
        if self.dtype not in DTYPES:
            raise InvalidFieldError("dtype", self.dtype, "one of " + ", ".join(DTYPES))
        if self.names is not None:
            names = tuple(self.names)
            if len(names) != shape[0] or not all(isinstance(n, str) and n for n in names):
                raise InvalidFieldError("names", self.names, f"{shape[0]} non-empty strings (one per entry)")
            object.__setattr__(self, "names", names)
        if self.input_shape is not None:
            ishape = tuple(self.input_shape)
            if math.prod(ishape) != math.prod(shape):
                raise InvalidFieldError("input_shape", self.input_shape, f"a shape of {math.prod(shape)} elements")
            object.__setattr__(self, "input_shape", ishape)
        if self.nullable and self.dtype == "int64":
            raise InvalidFieldError("nullable", self.nullable, "false for int64 features (NaN marks a missing value)")
        if self.bounds is not None:
            lo_hi = tuple(self.bounds)
            if len(lo_hi) != 2 or not all(isinstance(b, (int, float)) and math.isfinite(b) for b in lo_hi):
                raise InvalidFieldError("bounds", self.bounds, "(low, high), two finite numbers")
            if lo_hi[0] > lo_hi[1]:
                raise InvalidFieldError("bounds", self.bounds, "low <= high")
            object.__setattr__(self, "bounds", (float(lo_hi[0]), float(lo_hi[1])))

    @property
    def size(self) -> int:
        """Number of scalars per frame."""
        return math.prod(self.shape)

    def to_info(self) -> dict[str, Any]:
        """The ``info.json`` entry of this feature."""
        return {"dtype": self.dtype, "shape": list(self.shape), "names": list(self.names) if self.names else None}

    def same_schema(self, other: Feature) -> bool:
        """Whether two features store the same thing (dtype and shape)."""
        return self.dtype == other.dtype and self.shape == other.shape


def keypoint_names() -> tuple[str, ...]:
    """Names of the 63 entries of ``observation.hand_keypoints``: ``<landmark>.x|y|z`` in MediaPipe order."""
    from dexshare.robot.config import KEYPOINT_NAMES

    return tuple(f"{k}.{a}" for k in KEYPOINT_NAMES for a in "xyz")


def dexshare_features(
    state_dim: int,
    action_dim: int,
    *,
    state_names: Iterable[str] | None = None,
    action_names: Iterable[str] | None = None,
    hand_keypoints: bool = True,
) -> dict[str, Feature]:
    """The per-frame features of a dexshare teleoperation dataset.

    ``observation.state`` (state_dim,), ``action`` (the executed, shared action), ``action.human`` (the
    operator's action a_h), ``gamma`` (1,) (the agent's share), and ``observation.hand_keypoints`` (63,): the
    operator's 21 hand keypoints (21, 3) [m] flattened, nullable (an operator without a hand gives None).
    """
    a_names = tuple(action_names) if action_names is not None else None
    feats = {
        "observation.state": Feature((state_dim,), names=tuple(state_names) if state_names is not None else None),
        "action": Feature((action_dim,), names=a_names),
        "action.human": Feature((action_dim,), names=a_names),
        "gamma": Feature((1,), bounds=GAMMA_BOUNDS),
    }
    if hand_keypoints:
        feats["observation.hand_keypoints"] = Feature((63,), names=keypoint_names(), input_shape=(21, 3), nullable=True)
    return feats


def index_features() -> dict[str, Feature]:
    """The standard LeRobot index columns every frame carries."""
    return {
        "timestamp": Feature((1,), "float32"),
        "frame_index": Feature((1,), "int64"),
        "episode_index": Feature((1,), "int64"),
        "index": Feature((1,), "int64"),
        "task_index": Feature((1,), "int64"),
    }


def feature_from_info(name: str, entry: Mapping[str, Any], *, nullable: bool = False) -> Feature:
    """A :class:`Feature` from its ``info.json`` entry (``gamma`` is bounded to [0, 1], as dexshare records it)."""
    return Feature(
        tuple(int(n) for n in entry["shape"]),
        str(entry["dtype"]),
        tuple(entry["names"]) if entry.get("names") else None,
        (21, 3) if name == "observation.hand_keypoints" else None,
        nullable,
        GAMMA_BOUNDS if name == "gamma" else None,
    )


def arrow_type(feature: Feature) -> Any:
    """The arrow type lerobot's ``datasets.Features`` give this feature (scalar for shape (1,))."""
    import pyarrow as pa

    value = {"float32": pa.float32(), "float64": pa.float64(), "int64": pa.int64()}[feature.dtype]
    if feature.shape == (1,):
        return value
    return pa.list_(value, feature.shape[0])


def hf_feature(feature: Feature) -> dict[str, Any]:
    """The ``datasets`` feature description stored in the parquet schema metadata (as lerobot writes it)."""
    if feature.shape == (1,):
        return {"dtype": feature.dtype, "_type": "Value"}
    return {"feature": {"dtype": feature.dtype, "_type": "Value"}, "length": feature.shape[0], "_type": "Sequence"}


def info_dict(
    *,
    fps: int,
    features: Mapping[str, Feature],
    robot_type: str | None,
    chunks_size: int,
    data_files_size_mb: int,
    total_episodes: int = 0,
    total_frames: int = 0,
    total_tasks: int = 0,
) -> dict[str, Any]:
    """The content of ``meta/info.json`` (the keys lerobot's ``create_empty_dataset_info`` writes)."""
    return {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "total_episodes": total_episodes,
        "total_frames": total_frames,
        "total_tasks": total_tasks,
        "chunks_size": chunks_size,
        "data_files_size_in_mb": data_files_size_mb,
        "video_files_size_in_mb": VIDEO_FILE_SIZE_MB,
        "fps": fps,
        "splits": {"train": f"0:{total_episodes}"} if total_episodes else {},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": {name: f.to_info() for name, f in features.items()},
    }


# ------------------------------------------------------------------------------------------------ statistics
def feature_stats(values: np.ndarray) -> dict[str, np.ndarray] | None:
    """Statistics of one feature over the frames of one episode: ``values`` (T, n); NaN rows are left out.

    Returns None when no row is valid. Every statistic has shape (n,), ``count`` shape (1,), as in lerobot.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    x = x[~np.isnan(x).any(axis=1)]
    if len(x) == 0:
        return None
    stats = {
        "min": x.min(axis=0),
        "max": x.max(axis=0),
        "mean": x.mean(axis=0),
        "std": x.std(axis=0),
        "count": np.array([len(x)], dtype=np.int64),
    }
    qs = np.quantile(x, QUANTILES, axis=0)
    for key, q in zip(QUANTILE_KEYS, qs, strict=True):
        stats[key] = q
    return stats


def aggregate_stats(parts: Iterable[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Combine the statistics of disjoint sets of frames (lerobot's ``aggregate_feature_stats``).

    min / max / mean / std / count are exact (parallel variance); quantiles are count-weighted means.
    """
    parts = list(parts)
    counts = np.stack([np.asarray(p["count"], dtype=np.float64) for p in parts])  # (K, 1)
    means = np.stack([np.asarray(p["mean"], dtype=np.float64) for p in parts])
    variances = np.stack([np.asarray(p["std"], dtype=np.float64) ** 2 for p in parts])
    total = counts.sum(axis=0)
    mean = (means * counts).sum(axis=0) / total
    var = ((variances + (means - mean) ** 2) * counts).sum(axis=0) / total
    out = {
        "min": np.min(np.stack([p["min"] for p in parts]), axis=0),
        "max": np.max(np.stack([p["max"] for p in parts]), axis=0),
        "mean": mean,
        "std": np.sqrt(var),
        "count": total.astype(np.int64),
    }
    for key in QUANTILE_KEYS:
        if all(key in p for p in parts):
            out[key] = (np.stack([p[key] for p in parts]) * counts).sum(axis=0) / total
    return out


def stats_to_json(stats: Mapping[str, Mapping[str, np.ndarray]]) -> dict[str, dict[str, list[float] | list[int]]]:
    """``stats.json`` content: nested lists."""
    return {f: {k: np.asarray(v).tolist() for k, v in s.items()} for f, s in stats.items()}


def stats_from_json(data: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, np.ndarray]]:
    """Inverse of :func:`stats_to_json`."""
    return {f: {k: np.asarray(v) for k, v in s.items()} for f, s in data.items()}
