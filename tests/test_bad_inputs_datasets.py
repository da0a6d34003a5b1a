"""Bad inputs to the dataset writer, reader and the collect / train commands: one row per input.

Every row builds a tiny dataset in tmp_path, damages it (or not), runs one call, and asserts both the named
error and that nothing was lost or created: every file under tmp_path is byte-for-byte what it was before the
call (the lock files' pid line aside), and no new file or folder appeared.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.datasets._atomic import JOURNAL, LOCK_NAMES
from dexshare.datasets.lerobot_format import dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter
from dexshare.errors import (
    DatasetFileError,
    DatasetInfoError,
    DatasetLockedError,
    DatasetNotFoundError,
    DatasetPermissionError,
    DexshareError,
    EpisodeStateError,
    InvalidFieldError,
    InvalidFrameError,
    UnknownChoiceError,
)

STATE, ACT = 16, 7  # gripper_drawer's observation and action sizes, so that collect can append
DATA = "data/chunk-000/file-000.parquet"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"
FEATS = dexshare_features(STATE, ACT)


def _build(root: Path) -> None:
    """Two committed episodes, both successful (train can fit them)."""
    with DatasetWriter(root, fps=20, features=FEATS, robot_type="panda_gripper") as w:
        for e in range(2):
            for t in range(6):
                w.add_frame(
                    observation_state=np.full(STATE, 0.1 * t),
                    action=np.full(ACT, 0.01 * e),
                    action_human=np.zeros(ACT),
                    gamma=0.0,
                    hand_keypoints=None,
                )
            w.end_episode(task="open the drawer", success=True, mode="human", operator="expert")


def _tree(base: Path) -> dict[str, str]:
    out = {}
    for p in sorted(base.rglob("*")):
        rel = str(p.relative_to(base))
        if p.is_dir():
            out[rel + "/"] = "dir"
        elif p.name in LOCK_NAMES:
            out[rel] = "lock"
        else:
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


# ------------------------------------------------------------------------------------------ damage
def _truncate(rel: str) -> Callable[[Path], None]:
    def damage(root: Path) -> None:
        p = root / rel
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])

    return damage


def _garble_pages(rel: str) -> Callable[[Path], None]:
    """Overwrite the first page header, leaving the footer (row counts, schema) intact."""

    def damage(root: Path) -> None:
        p = root / rel
        b = bytearray(p.read_bytes())
        b[4:40] = b"\xff" * 36
        p.write_bytes(bytes(b))

    return damage


def _write(rel: str, text: str) -> Callable[[Path], None]:
    def damage(root: Path) -> None:
        (root / rel).write_text(text)

    return damage


def _delete(rel: str) -> Callable[[Path], None]:
    def damage(root: Path) -> None:
        (root / rel).unlink()

    return damage


def _info(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def damage(root: Path) -> None:
        info = json.loads((root / "meta/info.json").read_text())
        edit(info)
        (root / "meta/info.json").write_text(json.dumps(info))

    return damage


def _pending_journal(root: Path) -> None:
    """A commit whose writer was killed after its commit point: a journal naming a staged info.json."""
    tmp = root / "meta/info.json.tmp-1-dead"
    tmp.write_bytes((root / "meta/info.json").read_bytes())
    (root / JOURNAL).write_text(json.dumps({"renames": [["meta/info.json.tmp-1-dead", "meta/info.json"]]}))


def _half_created(root: Path) -> None:
    """Beside the dataset, what a creation killed while staging info.json leaves."""
    half = root.parent / "half"
    (half / "meta").mkdir(parents=True)
    (half / LOCK_NAMES[0]).touch()
    (half / "meta/info.json.tmp-1-dead").write_text('{"codebase')


# ----------------------------------------------------------------------------------------- actions
def _read(root: Path) -> None:
    DexshareDataset(root)


def _read_episode(root: Path) -> None:
    DexshareDataset(root).episode(0)


def _read_frames(root: Path) -> None:
    DexshareDataset(root).frames()


def _append(root: Path) -> None:
    with DatasetWriter(root) as w:
        w.add_frame(observation_state=np.zeros(STATE), action=np.zeros(ACT), action_human=np.zeros(ACT), gamma=0.0)
        w.end_episode(task="t", success=True, mode="human", operator="me")


def _add_frame(**bad: object) -> Callable[[Path], None]:
    def act(root: Path) -> None:
        w = DatasetWriter(root)
        try:
            ok = {"observation_state": np.zeros(STATE), "action": np.zeros(ACT), "action_human": np.zeros(ACT)}
            w.add_frame(**{**ok, "gamma": 0.5, **bad})
        finally:
            w.close(discard=True)

    return act


def _end_episode(**bad: object) -> Callable[[Path], None]:
    def act(root: Path) -> None:
        w = DatasetWriter(root)
        try:
            w.add_frame(observation_state=np.zeros(STATE), action=np.zeros(ACT), action_human=np.zeros(ACT), gamma=0)
            w.end_episode(**{"task": "t", "success": True, "mode": "human", "operator": "me", **bad})
        finally:
            w.close(discard=True)

    return act


def _second_writer(root: Path) -> None:
    w = DatasetWriter(root)
    try:
        DatasetWriter(root)
    finally:
        w.close()


def _closed_writer(root: Path) -> None:
    w = DatasetWriter(root)
    w.close()
    w.add_frame(observation_state=np.zeros(STATE), action=np.zeros(ACT), action_human=np.zeros(ACT), gamma=0.0)


def _new_writer(rel: str, **kw: object) -> Callable[[Path], None]:
    def act(root: Path) -> None:
        DatasetWriter(root.parent / rel, **kw)  # type: ignore[arg-type]

    return act


def _reader_at(rel: str) -> Callable[[Path], None]:
    def act(root: Path) -> None:
        DexshareDataset(root.parent / rel)

    return act


def _cli(*args: str) -> Callable[[Path], None]:
    """Run ``dexshare ARGS`` ({root} and {tmp} are replaced); re-raise the error class it names."""

    def act(root: Path) -> None:
        argv = [a.format(root=root, tmp=root.parent) for a in args]
        result = CliRunner().invoke(main, argv)
        assert result.exit_code != 0, result.output
        line = result.output.strip().splitlines()[-1]
        assert line.startswith("Error: "), result.output
        raise _NamedCliError(line.split(":")[1].strip(), line)

    return act


class _NamedCliError(Exception):
    def __init__(self, name: str, line: str) -> None:
        self.name = name
        super().__init__(line)


@dataclass(frozen=True)
class Case:
    name: str
    act: Callable[[Path], None]
    error: type[DexshareError]
    damage: Callable[[Path], None] | None = None
    readonly: str | None = None  # a folder made unwritable (chattr +i) before the call: "root" or "parent"


COLLECT = ["collect", "--task", "gripper_drawer", "--operator", "expert", "--episodes", "1"]
TRAIN = ["train", "--dataset", "{root}", "--out", "{tmp}/agent", "--kind", "bc", "--steps", "2"]

CASES = [
    # the reader: damaged files
    Case("reader-data-truncated", _read, DatasetFileError, _truncate(DATA)),
    Case("reader-data-pages-garbled", _read_episode, DatasetFileError, _garble_pages(DATA)),
    Case("reader-data-deleted", _read, DatasetFileError, _delete(DATA)),
    Case("reader-episodes-truncated", _read, DatasetFileError, _truncate(EPISODES)),
    Case("reader-episodes-text", _read, DatasetFileError, _write(EPISODES, "not parquet")),
    Case("reader-episodes-pages-garbled", _read, DatasetFileError, _garble_pages(EPISODES)),
    Case("reader-tasks-deleted", _read, DatasetFileError, _delete("meta/tasks.parquet")),
    Case("reader-tasks-truncated", _read, DatasetFileError, _truncate("meta/tasks.parquet")),
    Case("reader-stats-garbage", _read, DatasetFileError, _write("meta/stats.json", "{garbage")),
    Case("reader-stats-list", _read, DatasetFileError, _write("meta/stats.json", "[1, 2]")),
    Case("reader-stats-strings", _read, DatasetFileError, _write("meta/stats.json", '{"action": {"min": ["a"]}}')),
    Case("reader-info-garbage", _read, DatasetFileError, _write("meta/info.json", "{'fps': 20")),
    Case("reader-info-list", _read, DatasetInfoError, _write("meta/info.json", "[]")),
    Case("reader-info-no-fps", _read, DatasetInfoError, _info(lambda i: i.pop("fps"))),
    Case("reader-info-no-features", _read, DatasetInfoError, _info(lambda i: i.pop("features"))),
    Case("reader-info-fps-string", _read, DatasetInfoError, _info(lambda i: i.update(fps="20"))),
    Case("reader-info-fps-zero", _read, DatasetInfoError, _info(lambda i: i.update(fps=0))),
    Case("reader-info-features-list", _read, DatasetInfoError, _info(lambda i: i.update(features=["action"]))),
    Case("reader-info-feature-not-object", _read, DatasetInfoError, _info(lambda i: i["features"].update(action=4))),
    Case(
        "reader-info-shape-vs-data", _read, DatasetInfoError, _info(lambda i: i["features"]["action"].update(shape=[5]))
    ),
    Case(
        "reader-info-shape-string", _read, DatasetInfoError, _info(lambda i: i["features"]["action"].update(shape="7"))
    ),
    Case(
        "reader-info-shape-2d", _read, DatasetInfoError, _info(lambda i: i["features"]["action"].update(shape=[2, 2]))
    ),
    Case(
        "reader-info-dtype", _read, DatasetInfoError, _info(lambda i: i["features"]["action"].update(dtype="float16"))
    ),
    Case("reader-info-names", _read, DatasetInfoError, _info(lambda i: i["features"]["action"].update(names=["a"]))),
    Case("reader-info-no-index-feature", _read, DatasetInfoError, _info(lambda i: i["features"].pop("index"))),
    Case("reader-info-totals-string", _read, DatasetInfoError, _info(lambda i: i.update(total_episodes="2"))),
    Case("reader-info-robot-type", _read, DatasetInfoError, _info(lambda i: i.update(robot_type=3))),
    Case("reader-info-version", _read, UnknownChoiceError, _info(lambda i: i.update(codebase_version="v2.1"))),
    Case("reader-frames-data-garbled", _read_frames, DatasetFileError, _garble_pages(DATA)),
    Case("reader-typo-path", _reader_at("typo/path"), DatasetNotFoundError),
    Case("reader-file-path", _reader_at("ds/meta/info.json"), DatasetNotFoundError),
    Case("reader-empty-folder", _reader_at("ds/data"), DatasetNotFoundError),
    Case("reader-unfinished-commit-readonly", _read, DatasetPermissionError, _pending_journal, readonly="meta"),
    # the writer appending to a damaged dataset
    Case("append-data-truncated", _append, DatasetFileError, _truncate(DATA)),
    Case("append-data-pages-garbled", _append, DatasetFileError, _garble_pages(DATA)),
    Case("append-episodes-truncated", _append, DatasetFileError, _truncate(EPISODES)),
    Case("append-tasks-deleted", _append, DatasetFileError, _delete("meta/tasks.parquet")),
    Case("append-info-no-chunks-size", _append, DatasetInfoError, _info(lambda i: i.pop("chunks_size"))),
    Case("append-info-size-mb-float", _append, DatasetInfoError, _info(lambda i: i.update(data_files_size_in_mb=1.5))),
    Case("append-stats-garbage", _append, DatasetFileError, _write("meta/stats.json", "nan nan")),
    # the writer: bad values, bad folders
    Case("add-frame-gamma-above-1", _add_frame(gamma=1.7), InvalidFrameError),
    Case("add-frame-gamma-below-0", _add_frame(gamma=-0.1), InvalidFrameError),
    Case("add-frame-gamma-nan", _add_frame(gamma=float("nan")), InvalidFrameError),
    Case("end-episode-round-negative", _end_episode(round_index=-1), InvalidFieldError),
    Case("end-episode-round-float", _end_episode(round_index=1.5), InvalidFieldError),
    Case("second-writer", _second_writer, DatasetLockedError),
    Case("closed-writer", _closed_writer, EpisodeStateError),
    Case("new-writer-no-fps", _new_writer("fresh"), DatasetNotFoundError),
    Case("new-writer-no-fps-half-created", _new_writer("half"), DatasetNotFoundError, _half_created),
    Case("reader-half-created", _reader_at("half"), DatasetNotFoundError, _half_created),
    Case("new-writer-not-empty", _new_writer("ds/meta", fps=20, features=FEATS), DatasetNotFoundError),
    Case(
        "new-writer-readonly-parent",
        _new_writer("fresh", fps=20, features=FEATS),
        DatasetPermissionError,
        None,
        "parent",
    ),
    Case(
        "new-writer-under-readonly",
        _new_writer("locked/a/b", fps=20, features=FEATS),
        DatasetPermissionError,
        None,
        "locked",
    ),
    Case("append-readonly-folder", _append, DatasetPermissionError, readonly="root"),
    # the CLI
    Case("collect-round-negative", _cli(*COLLECT, "--round", "-1", "--out", "{tmp}/new"), InvalidFieldError),
    Case("collect-episodes-negative", _cli(*COLLECT, "--episodes", "-2", "--out", "{tmp}/new"), InvalidFieldError),
    Case("collect-readonly-out", _cli(*COLLECT, "--out", "{tmp}/new"), DatasetPermissionError, None, "parent"),
    Case("collect-readonly-dataset", _cli(*COLLECT, "--out", "{root}"), DatasetPermissionError, None, "root"),
    Case("collect-append-data-truncated", _cli(*COLLECT, "--out", "{root}"), DatasetFileError, _truncate(DATA)),
    Case("collect-append-episodes-text", _cli(*COLLECT, "--out", "{root}"), DatasetFileError, _write(EPISODES, "x")),
    Case(
        "collect-append-info-no-fps", _cli(*COLLECT, "--out", "{root}"), DatasetInfoError, _info(lambda i: i.pop("fps"))
    ),
    Case("train-data-garbled", _cli(*TRAIN), DatasetFileError, _garble_pages(DATA)),
    Case("train-episodes-truncated", _cli(*TRAIN), DatasetFileError, _truncate(EPISODES)),
    Case("train-info-no-features", _cli(*TRAIN), DatasetInfoError, _info(lambda i: i.pop("features"))),
    Case("train-stats-garbage", _cli(*TRAIN), DatasetFileError, _write("meta/stats.json", "{")),
    Case("train-tasks-deleted", _cli(*TRAIN), DatasetFileError, _delete("meta/tasks.parquet")),
]


def _make_readonly(path: Path) -> Callable[[], None]:
    """Make ``path`` and all in it unwritable, even for root (chattr -R +i), or skip; return the undo."""
    if shutil.which("chattr") is None:
        pytest.skip("needs chattr to make a folder read-only for this user")
    if subprocess.run(["chattr", "-R", "+i", str(path)], capture_output=True).returncode != 0:
        pytest.skip(f"chattr +i {path} failed (not root, or a file system without the immutable flag)")
    return lambda: subprocess.run(["chattr", "-R", "-i", str(path)], check=True)


def test_enough_rows():
    assert len(CASES) >= 30 and len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_raises_a_named_error_and_changes_nothing(case, tmp_path):
    root = tmp_path / "ds"
    _build(root)
    (tmp_path / "locked").mkdir()
    if case.damage is not None:
        case.damage(root)
    undo = None
    if case.readonly is not None:
        target = {"root": root, "parent": tmp_path, "meta": root / "meta", "locked": tmp_path / "locked"}
        undo = _make_readonly(target[case.readonly])
    before = _tree(tmp_path)
    try:
        with pytest.raises((DexshareError, _NamedCliError)) as info:
            case.act(root)
    finally:
        if undo is not None:
            undo()
    got = info.value.name if isinstance(info.value, _NamedCliError) else type(info.value).__name__
    assert got == case.error.__name__, str(info.value)
    if not isinstance(info.value, _NamedCliError):
        assert isinstance(info.value, case.error)
    assert _tree(tmp_path) == before  # nothing lost, nothing created
