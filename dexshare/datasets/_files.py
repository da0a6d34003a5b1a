"""Shared pieces of the dataset writer and reader: episode records, parquet schemas and file helpers."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dexshare.datasets import lerobot_format as fmt
from dexshare.datasets.lerobot_format import Feature
from dexshare.errors import (
    DatasetCorruptError,
    DatasetFileError,
    DatasetInfoError,
    DatasetNotFoundError,
    InvalidFieldError,
    UnknownChoiceError,
)

PARQUET_EXPECTED = "a complete parquet file as DatasetWriter or lerobot writes it (restore it from a copy)"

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


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _parquet_error(root: Path, rel: str, exc: BaseException) -> DatasetFileError:
    reason = " ".join(str(exc).split())  # pyarrow's messages span lines
    problem = "the file is missing" if isinstance(exc, FileNotFoundError) else f"unreadable ({reason})"
    return DatasetFileError(str(root), rel, problem, PARQUET_EXPECTED)


def read_parquet(root: Path, rel: str, columns: Sequence[str] | Callable[[str], bool] | None = None) -> Any:
    """``root / rel`` as an arrow table; a missing, truncated or garbled file raises :class:`DatasetFileError`.

    ``columns``: the columns to read, or a predicate on column names; None: all.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        with pq.ParquetFile(root / rel) as f:
            if callable(columns):
                keep = columns
                return f.read(columns=[c for c in f.schema_arrow.names if keep(c)])
            return f.read(columns=list(columns) if columns is not None else None)
    except (OSError, pa.ArrowException) as exc:
        raise _parquet_error(root, rel, exc) from None


def read_parquet_metadata(root: Path, rel: str) -> Any:
    """The parquet footer of ``root / rel`` (row count, schema), or :class:`DatasetFileError`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_metadata(root / rel)
    except (OSError, pa.ArrowException) as exc:
        raise _parquet_error(root, rel, exc) from None


def _read_json(root: Path, rel: str, expected: str) -> Any:
    try:
        return json.loads((root / rel).read_text())
    except FileNotFoundError:
        raise DatasetFileError(str(root), rel, "the file is missing", expected) from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DatasetFileError(str(root), rel, f"not valid JSON ({exc})", expected) from None


INFO_EXPECTED = "a JSON object with codebase_version, fps, features and the totals, as DatasetWriter writes it"


def _read_info(root: Path, *, writer: bool = False) -> dict[str, Any]:
    """``meta/info.json``, its fields checked (``writer``: the fields the writer needs too)."""
    if not root.is_dir():
        hint = "the path is a file" if root.exists() else "the folder does not exist"
        raise DatasetNotFoundError(str(root), hint=hint)
    if not (root / fmt.INFO_PATH).is_file():
        raise DatasetNotFoundError(str(root))
    info = _read_json(root, fmt.INFO_PATH, INFO_EXPECTED)
    if not isinstance(info, dict):
        raise DatasetInfoError(str(root), "(the whole file)", type(info).__name__, INFO_EXPECTED)
    version = info.get("codebase_version")
    if version != fmt.CODEBASE_VERSION:
        raise UnknownChoiceError("dataset codebase_version", version, [fmt.CODEBASE_VERSION])
    _check_info(root, info, writer=writer)
    return info


def _check_info(root: Path, info: Mapping[str, Any], *, writer: bool) -> None:
    r = str(root)
    ints = {"fps": 1, "total_episodes": 0, "total_frames": 0}
    if writer:
        ints |= {"chunks_size": 1, "data_files_size_in_mb": 1}
    for key, low in ints.items():
        value = info.get(key)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise DatasetInfoError(r, key, value, f"an integer >= {low}" + (" [Hz]" if key == "fps" else ""))
    if "total_tasks" in info and (not _is_int(info["total_tasks"]) or info["total_tasks"] < 0):
        raise DatasetInfoError(r, "total_tasks", info["total_tasks"], "an integer >= 0")
    if info.get("robot_type") is not None and not isinstance(info["robot_type"], str):
        raise DatasetInfoError(r, "robot_type", info["robot_type"], "a string or null")
    feats = info.get("features")
    if not isinstance(feats, dict) or not feats:
        raise DatasetInfoError(r, "features", feats, "a non-empty object {name: {dtype, shape, names}}")
    dexshare = info.get("dexshare", {})
    nullable = dexshare.get("nullable", []) if isinstance(dexshare, dict) else None
    if not isinstance(nullable, list) or not all(isinstance(n, str) for n in nullable):
        raise DatasetInfoError(r, "dexshare.nullable", nullable, "a list of feature names")
    for name, entry in feats.items():
        where = f"features[{name!r}]"
        if not isinstance(entry, dict):
            raise DatasetInfoError(r, where, entry, "an object {dtype, shape, names}")
        if entry.get("dtype") == "video":  # lerobot's camera streams (videos/), not per-frame parquet columns
            if writer:
                raise DatasetInfoError(r, where + ".dtype", "video", "no video features: dexshare writes no videos")
            shape = entry.get("shape")
            if not isinstance(shape, list) or len(shape) != 3 or not all(_is_int(n) and n >= 1 for n in shape):
                raise DatasetInfoError(r, where + ".shape", shape, "[height, width, channels] positive integers")
            continue
        if entry.get("dtype") not in fmt.DTYPES:
            raise DatasetInfoError(r, where + ".dtype", entry.get("dtype"), "one of " + ", ".join(fmt.DTYPES))
        shape = entry.get("shape")
        if not isinstance(shape, list) or len(shape) != 1 or not _is_int(shape[0]) or shape[0] < 1:
            raise DatasetInfoError(r, where + ".shape", shape, "[n] with n a positive integer")
        names = entry.get("names")
        if names is not None and (
            not isinstance(names, list) or len(names) != shape[0] or not all(isinstance(n, str) and n for n in names)
        ):
            raise DatasetInfoError(r, where + ".names", names, f"null or {shape[0]} non-empty strings")
        if name in nullable and entry["dtype"] == "int64":
            raise DatasetInfoError(r, "dexshare.nullable", nullable, "float features only")
    missing = [n for n in fmt.INDEX_FEATURES if n not in feats]
    if missing:
        raise DatasetInfoError(r, "features", sorted(feats), "the index features too: " + ", ".join(missing))


STATS_EXPECTED = "a JSON object {feature: {statistic: list of numbers}}"


def _read_stats(root: Path) -> dict[str, dict[str, Any]]:
    """``meta/stats.json`` as arrays ({} when absent, as for a dataset with no episode)."""
    if not (root / fmt.STATS_PATH).exists():
        return {}
    data = _read_json(root, fmt.STATS_PATH, STATS_EXPECTED)
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise DatasetFileError(str(root), fmt.STATS_PATH, f"a {type(data).__name__} of the wrong shape", STATS_EXPECTED)
    try:
        stats = fmt.stats_from_json(data)
        bad = [f"{f}/{k}" for f, s in stats.items() for k, v in s.items() if v.dtype.kind not in "iuf"]
    except (TypeError, ValueError) as exc:
        raise DatasetFileError(str(root), fmt.STATS_PATH, f"ragged values ({exc})", STATS_EXPECTED) from None
    if bad:
        raise DatasetFileError(str(root), fmt.STATS_PATH, f"non-numeric values at {bad[:3]}", STATS_EXPECTED)
    return stats


def _read_tasks(root: Path, info: Mapping[str, Any]) -> tuple[str, ...]:
    """The task strings in task_index order; the file must exist once a task or an episode is recorded."""
    import numpy as np

    rel = fmt.TASKS_PATH
    expected_n = info.get("total_tasks", 0)
    if not (root / rel).exists():
        if expected_n or info["total_episodes"]:
            raise DatasetFileError(
                str(root),
                rel,
                f"the file is missing, but info.json counts {expected_n} tasks and {info['total_episodes']} episodes",
                "meta/tasks.parquet with one row per task (restore it from a copy)",
            )
        return ()
    t = read_parquet(root, rel)
    task_col = "task" if "task" in t.column_names else "__index_level_0__"
    if "task_index" not in t.column_names or task_col not in t.column_names:
        raise DatasetFileError(str(root), rel, f"columns {t.column_names}", "columns task_index and task")
    order = np.argsort(t.column("task_index").to_numpy())
    tasks = tuple(t.column(task_col).to_pylist()[i] for i in order)
    if not all(isinstance(x, str) for x in tasks):
        raise DatasetFileError(str(root), rel, "a task that is not a string", "one task string per row")
    if "total_tasks" in info and len(tasks) != expected_n:
        raise DatasetCorruptError(str(root), f"info.json counts {expected_n} tasks, {rel} holds {len(tasks)}")
    return tasks


def _nullable_from_info(info: Mapping[str, Any]) -> list[str]:
    return list(info.get("dexshare", {}).get("nullable", []))


def _features_from_info(info: Mapping[str, Any]) -> dict[str, Feature]:
    nullable = set(_nullable_from_info(info))
    return {
        n: fmt.feature_from_info(n, e, nullable=n in nullable)
        for n, e in info["features"].items()
        if e.get("dtype") != "video"
    }


def _videos_from_info(info: Mapping[str, Any]) -> dict[str, tuple[int, ...]]:
    """Lerobot's video features: name -> (height, width, channels)."""
    return {n: tuple(e["shape"]) for n, e in info["features"].items() if e.get("dtype") == "video"}


def _read_episode_rows(root: Path, columns: Sequence[str] | Callable[[str], bool] | None = None) -> Any:
    """All rows of meta/episodes (every chunk and file, in order) as one arrow table, or None.

    ``columns`` as in :func:`read_parquet`.
    """
    import pyarrow as pa

    paths = sorted((root / fmt.EPISODES_DIR).glob("*/*.parquet"))
    if not paths:
        return None
    tables = [read_parquet(root, str(p.relative_to(root)), columns) for p in paths]
    try:
        return pa.concat_tables(tables, promote_options="permissive")
    except pa.ArrowException as exc:
        raise DatasetCorruptError(str(root), f"the meta/episodes files disagree in their columns ({exc})") from None


def check_data_schema(root: Path, rel: str, schema: Any, features: Mapping[str, Feature]) -> None:
    """Raise when a data file lacks a feature's column or stores another shape than info.json gives."""
    import pyarrow as pa

    for name, feat in features.items():
        if name not in schema.names:
            raise DatasetCorruptError(str(root), f"{rel} lacks the column {name!r} that meta/info.json lists")
        t = schema.field(name).type
        if pa.types.is_fixed_size_list(t):
            stored: int | None = t.list_size
        elif pa.types.is_list(t) or pa.types.is_large_list(t):
            continue  # variable-length lists: checked when read
        else:
            stored = 1
        if stored != feat.shape[0]:
            raise DatasetInfoError(
                str(root), f"features[{name!r}].shape", list(feat.shape), f"[{stored}], the shape {rel} stores"
            )


def _mb(path: Path) -> float:
    return path.stat().st_size / 2**20 if path.exists() else 0.0


def _same_schema(root: Path, path: Path, schema: Any) -> bool:
    """Whether the parquet file at ``path`` (if any) has ``schema``'s columns and types.

    A file written by another tool (lerobot appending) may not; the next episode then starts a new file.
    """
    if not path.exists():
        return True
    stored = read_parquet_metadata(root, str(path.relative_to(root))).schema.to_arrow_schema()
    return bool(stored.remove_metadata().equals(schema.remove_metadata()))


def _next_file(chunk: int, file: int, chunks_size: int) -> tuple[int, int]:
    return (chunk + 1, 0) if file == chunks_size - 1 else (chunk, file + 1)
