"""Shared pieces of the dataset writer and reader: episode records, parquet schemas and file helpers."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dexshare.datasets import lerobot_format as fmt
from dexshare.datasets.lerobot_format import Feature
from dexshare.errors import (
    DatasetCorruptError,
    DatasetNotFoundError,
    InvalidFieldError,
    UnknownChoiceError,
)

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
