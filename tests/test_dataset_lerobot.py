"""The real lerobot package loads a dexshare dataset (and appends to it), run in its own environment.

``make test-lerobot`` creates ``.venv-lerobot`` (tests/lerobot_check.requirements.txt + lerobot 0.4.4 with
--no-deps) and runs this test; it skips where that environment is absent. DEXSHARE_LEROBOT_PYTHON overrides
the interpreter.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from dexshare.datasets.lerobot_format import dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter

ROOT = Path(__file__).resolve().parents[1]
PYTHON = Path(os.environ.get("DEXSHARE_LEROBOT_PYTHON", ROOT / ".venv-lerobot" / "bin" / "python"))
FEATURES = ("observation.state", "action", "action.human", "gamma", "observation.hand_keypoints")


@pytest.mark.slow
def test_real_lerobot_loads_and_appends(tmp_path):
    if not PYTHON.exists():
        pytest.skip(f"needs the lerobot environment at {PYTHON} (make test-lerobot creates it)")
    root = tmp_path / "ds"
    rng = np.random.default_rng(0)
    expected = {k: [] for k in FEATURES}
    lengths, task_of = [], []
    tasks = ["pick the cube", "open the door"]
    with DatasetWriter(root, fps=30, features=dexshare_features(12, 22), robot_type="allegro_right") as w:
        for e in range(4):
            n = 20 + 7 * e
            for t in range(n):
                v = {
                    "observation.state": rng.normal(size=12),
                    "action": rng.normal(size=22),
                    "action.human": rng.normal(size=22),
                    "gamma": np.array([rng.uniform()]),
                    "observation.hand_keypoints": rng.normal(size=(21, 3)) if t % 4 else None,
                }
                w.add_frame(v)
                for k in FEATURES:
                    x = v[k]
                    expected[k].append(np.full(63, np.nan) if x is None else np.asarray(x, np.float32).reshape(-1))
            w.end_episode(task=tasks[e % 2], success=bool(e % 2), mode="shared", operator="sim", round_index=e)
            lengths.append(n)
            task_of.append(tasks[e % 2])
    # A half-written temp file, as a recorder killed mid-commit leaves it: lerobot must not see it.
    (root / "data/chunk-000/file-000.parquet.tmp-1-dead").write_bytes(b"PAR1 truncated")
    exp = tmp_path / "expected.npz"
    np.savez(
        exp,
        **{k: np.stack(v) for k, v in expected.items()},
        episode_lengths=np.array(lengths),
        tasks=np.array(tasks),
        fps=np.array(30),
        task_of_episode=np.array(task_of),
    )
    proc = subprocess.run(
        [str(PYTHON), str(ROOT / "tests" / "lerobot_check.py"), str(root), str(exp), "--append"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["ok"] and result["codebase_version"] == "v3.0" and result["frames"] == sum(lengths)
    # The episode lerobot's own writer appended reads back in dexshare, and dexshare appends after it.
    appended = json.loads(exp.with_suffix(".appended.json").read_text())
    ds = DexshareDataset(root)
    assert ds.num_episodes == 5 and ds.tasks[-1] == "appended by lerobot" and ds.episodes[-1].success is None
    np.testing.assert_allclose(ds.episode(4)["action"], np.array(appended["action"]), atol=1e-6)
    with DatasetWriter(root) as w:
        w.add_frame(observation_state=np.zeros(12), action=np.ones(22), action_human=np.ones(22), gamma=0.0)
        w.end_episode(task="pick the cube", success=True, mode="human", operator="after lerobot")
    ds = DexshareDataset(root)
    assert ds.num_episodes == 6 and ds.frames(features=["index"])["index"].tolist() == list(range(ds.num_frames))
