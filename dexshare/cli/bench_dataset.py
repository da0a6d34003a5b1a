"""Command-line entry points of the learn layer: ``dexshare bench dataset``."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, one_core, print_json


@click.command("dataset")
@click.option("--episodes", default=50, show_default=True, help="Episodes to record.")
@click.option("--frames", default=200, show_default=True, help="Frames per episode.")
@click.option("--file-mb", default=16, show_default=True, help="data_files_size_mb of the writer.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_dataset(episodes: int, frames: int, file_mb: int, as_json: bool) -> None:
    """Dataset writer/reader: atomic commit time per episode, read speed, files written (Allegro-sized frames)."""
    from dexshare.datasets.lerobot_format import dexshare_features
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.datasets.writer import DatasetWriter

    one_core()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "ds"
        commit_ms = []
        t_add = 0.0
        with DatasetWriter(root, fps=30, features=dexshare_features(38, 22), data_files_size_mb=file_mb) as w:
            for e in range(episodes):
                data = rng.normal(size=(frames, 38 + 22 + 22 + 1 + 63))
                data[:, 82] = rng.uniform(size=frames)  # gamma in [0, 1]
                t0 = time.perf_counter()
                for row in data:
                    w.add_frame(
                        observation_state=row[:38],
                        action=row[38:60],
                        action_human=row[60:82],
                        gamma=row[82],
                        hand_keypoints=row[83:].reshape(21, 3),
                    )
                t1 = time.perf_counter()
                w.end_episode(task="bench", success=True, mode="shared", operator="bench", round_index=e // 10)
                commit_ms.append((time.perf_counter() - t1) * 1e3)
                t_add += t1 - t0
        t0 = time.perf_counter()
        ds = DexshareDataset(root)
        t_open = time.perf_counter() - t0
        t0 = time.perf_counter()
        total = sum(len(ds.episode(i)["action"]) for i in range(ds.num_episodes))
        t_read = time.perf_counter() - t0
        n_files = len(list((root / "data").glob("*/*.parquet")))
        size_mb = sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 2**20
    row = {
        "episodes": episodes,
        "frames_per_episode": frames,
        "us_per_add_frame": round(t_add / (episodes * frames) * 1e6, 2),
        "commit_ms_mean": round(float(np.mean(commit_ms)), 2),
        "commit_ms_max": round(float(np.max(commit_ms)), 2),
        "open_ms": round(t_open * 1e3, 2),
        "read_frames_per_s": round(total / t_read),
        "data_files": n_files,
        "dataset_mb": round(size_mb, 2),
    }
    if as_json:
        print_json(row)
    else:
        click.echo(" ".join(f"{k}={v}" for k, v in row.items()))
