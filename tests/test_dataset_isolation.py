"""Readers beside a writer, and creation under SIGKILL: real processes and real files.

- readers see committed state only and never keep a writer from opening the folder;
- a reader creates nothing (no folder, no lock file);
- a process killed at a random moment while creating a dataset leaves a folder the next writer uses.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.datasets import _atomic
from dexshare.datasets.lerobot_format import dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter
from dexshare.errors import DatasetNotFoundError, EpisodeStateError

FEATS = dexshare_features(3, 2, hand_keypoints=False)


def _episode(w: DatasetWriter, n: int = 3, value: float = 0.0) -> None:
    for _ in range(n):
        w.add_frame(observation_state=np.full(3, value), action=np.full(2, value), action_human=np.zeros(2), gamma=0.5)
    w.end_episode(task="t", success=True, mode="shared", operator="me")


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_reads_during_commits_have_no_error():
    """The benchmark's short form: a writer process reopens and commits while a reader process reads 500 times."""
    result = CliRunner().invoke(main, ["bench", "dataset-reads", "--reads", "500", "--frames", "10", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.output)
    assert row["reads"] == 500 and row["total_errors"] == 0, row
    assert row["reader_errors"] == {} and row["writer_errors"] == {} and row["reads_that_went_back"] == 0
    assert row["writer_opens"] >= 2 and row["episodes_seen_by_reader"] >= 2 and row["final_dataset_ok"]


def test_a_reader_never_keeps_a_writer_from_opening(tmp_path):
    root = tmp_path / "ds"
    with DatasetWriter(root, fps=10, features=FEATS) as w:
        _episode(w)
    with _atomic.reading(root) as locked:  # a reader in the middle of a read
        assert locked
        w = DatasetWriter(root)  # opens: readers never hold the writer lock
        done = threading.Event()

        def commit() -> None:
            _episode(w, value=1.0)
            done.set()

        t = threading.Thread(target=commit)
        t.start()
        time.sleep(0.3)
        assert not done.is_set()  # the commit waits for the reader to finish its read
    t.join(10)
    assert done.is_set()
    w.close()
    assert DexshareDataset(root).num_episodes == 2


def test_a_reader_creates_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DatasetNotFoundError, match="does not exist"):
        DexshareDataset("typo/path")
    assert list(tmp_path.iterdir()) == []
    root = tmp_path / "ds"
    with DatasetWriter(root, fps=10, features=FEATS) as w:
        _episode(w)
    for name in _atomic.LOCK_NAMES:  # as a dataset written by lerobot alone
        (root / name).unlink()
    before = sorted(p.name for p in root.iterdir())
    assert DexshareDataset(root).num_episodes == 1
    assert sorted(p.name for p in root.iterdir()) == before


def test_an_interrupted_creation_by_an_older_writer_is_cleaned_or_finished(tmp_path):
    # Killed while staging info.json: a lock file and a temp, no journal. The next writer creates the dataset.
    root = tmp_path / "staged"
    (root / "meta").mkdir(parents=True)
    (root / _atomic.LOCK_NAME).touch()
    (root / f"meta/info.json.tmp-{_dead_pid()}-beef").write_text('{"codebase')
    with DatasetWriter(root, fps=10, features=FEATS) as w:
        _episode(w)
    assert DexshareDataset(root).num_episodes == 1 and _atomic.temp_files(root) == []
    # Killed after the commit point: the journal names the staged info.json. The next writer finishes it.
    src = tmp_path / "src"
    with DatasetWriter(src, fps=10, features=FEATS):
        pass
    root = tmp_path / "journaled"
    (root / "meta").mkdir(parents=True)
    (root / "meta/info.json.tmp-1-beef").write_bytes((src / "meta/info.json").read_bytes())
    (root / _atomic.JOURNAL).write_text(json.dumps({"renames": [["meta/info.json.tmp-1-beef", "meta/info.json"]]}))
    with DatasetWriter(root) as w:  # no fps/features: the committed creation is opened
        assert w.fps == 10
        _episode(w)
    assert DexshareDataset(root).num_episodes == 1


def test_a_dead_creators_build_folder_is_removed(tmp_path):
    stale = tmp_path / f".ds{_atomic.NEW_MARK}{_dead_pid()}-beef"
    (stale / "meta").mkdir(parents=True)
    (stale / _atomic.LOCK_NAME).touch()
    with DatasetWriter(tmp_path / "ds", fps=10, features=FEATS) as w:
        _episode(w)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


CREATOR = textwrap.dedent(
    """
    import sys
    import numpy as np
    from dexshare.datasets.lerobot_format import dexshare_features
    from dexshare.datasets.writer import DatasetWriter

    print("READY", flush=True)
    sys.stdin.readline()
    w = DatasetWriter(sys.argv[1], fps=10, features=dexshare_features(3, 2, hand_keypoints=False))
    for _ in range(3):
        w.add_frame(observation_state=np.zeros(3), action=np.zeros(2), action_human=np.zeros(2), gamma=0.5)
    w.end_episode(task="t", success=True, mode="shared", operator="me")
    print("DONE", flush=True)
    """
)


def test_sigkill_at_random_moments_during_creation_leaves_a_usable_folder(tmp_path):
    script = tmp_path / "creator.py"
    script.write_text(CREATOR)
    t0 = time.perf_counter()
    with DatasetWriter(tmp_path / "timing", fps=10, features=FEATS) as w:
        _episode(w)
    create_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    outcomes = []
    for trial in range(12):
        root = tmp_path / f"ds{trial}"
        if trial % 2:
            root.mkdir()  # an empty folder given by the user
        proc = subprocess.Popen(
            [sys.executable, str(script), str(root)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert proc.stdout is not None and proc.stdin is not None
        assert proc.stdout.readline().strip() == "READY"
        proc.stdin.write("go\n")
        proc.stdin.flush()
        time.sleep(rng.uniform(0.0, 1.5 * create_s))
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        # The folder is absent, holds only what an interrupted creation leaves, or is a whole dataset.
        if not (root / "meta/info.json").exists():
            assert not root.exists() or _atomic.creation_remnants(root) is not None, sorted(root.rglob("*"))
            before = 0
            outcomes.append("nothing")
        else:
            before = DexshareDataset(root).num_episodes
            outcomes.append(f"{before} episodes")
        with DatasetWriter(root, fps=10, features=FEATS) as w:  # create or append: never "not empty"
            assert w.total_episodes == before
            _episode(w, value=2.0)
        ds = DexshareDataset(root)
        assert ds.num_episodes == before + 1 and ds.episodes[-1].length == 3
        leftovers = [p.name for p in tmp_path.iterdir() if _atomic.NEW_MARK in p.name]
        assert leftovers == [], (trial, leftovers)
    assert len(outcomes) == 12, outcomes


def test_a_commit_that_fails_after_its_commit_point_stops_the_writer_and_is_finished_on_reopen(tmp_path):
    root = tmp_path / "ds"
    w = DatasetWriter(root, fps=10, features=FEATS)
    _episode(w)

    def fail() -> None:
        raise OSError("disk gone")

    w._before_apply = fail
    with pytest.raises(OSError, match="disk gone"):
        _episode(w, value=1.0)
    with pytest.raises(EpisodeStateError, match="failed after its commit point"):
        _episode(w)
    ds = DexshareDataset(root)  # the journaled commit is committed: the reader finishes it
    assert ds.recovery.rolled_forward and ds.num_episodes == 2
    w.close(discard=True)
    with DatasetWriter(root) as w2:
        _episode(w2, value=3.0)
    assert DexshareDataset(root).num_episodes == 3


def test_an_uncommitted_failure_leaves_the_writer_usable(tmp_path):
    root = tmp_path / "ds"
    w = DatasetWriter(root, fps=10, features=FEATS)

    def fail(target) -> None:
        raise OSError("no space left")

    w._on_stage = fail
    with pytest.raises(OSError, match="no space"):
        _episode(w)
    assert _atomic.temp_files(root) == []  # its temp files were removed
    w._on_stage = None
    w.discard_episode()
    _episode(w)
    w.close()
    assert DexshareDataset(root).num_episodes == 1
