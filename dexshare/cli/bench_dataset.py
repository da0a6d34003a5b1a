"""Command-line entry points of the learn layer: ``dexshare bench dataset``."""

from __future__ import annotations

import json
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


# ------------------------------------------------------------------------------------ dataset-reads
_STATE, _ACT = 6, 7


def _episode_length(e: int, frames: int) -> int:
    return frames + e % 5


def _writer_main(root: str, stop: str, frames: int, per_open: int) -> None:
    """Writer process: reopen ``root`` and commit ``per_open`` episodes, until the file ``stop`` exists.

    Episode ``e`` has ``frames + e % 5`` frames whose ``action`` is ``[e, t, 0...]``. Prints one JSON line.
    """
    from collections import Counter

    from dexshare.datasets.lerobot_format import dexshare_features
    from dexshare.datasets.writer import DatasetWriter
    from dexshare.errors import DexshareError

    feats = dexshare_features(_STATE, _ACT, hand_keypoints=False)
    errors: Counter[str] = Counter()
    opens = committed = 0
    while not Path(stop).exists():
        try:
            with DatasetWriter(root, fps=30, features=feats, robot_type="bench") as w:
                opens += 1
                for _ in range(per_open):
                    e = w.total_episodes
                    for t in range(_episode_length(e, frames)):
                        action = np.zeros(_ACT)
                        action[:2] = e, t
                        w.add_frame(observation_state=np.full(_STATE, e), action=action, action_human=action, gamma=0.5)
                    w.end_episode(task=f"task {e % 3}", success=bool(e % 2), mode="shared", operator="bench")
                    committed += 1
                    if committed == 1:
                        print("COMMITTED", flush=True)
        except (DexshareError, OSError) as exc:
            errors[type(exc).__name__] += 1
    print(json.dumps({"opens": opens, "committed": committed, "errors": dict(errors)}), flush=True)


def _check_read(root: str, reads_done: int, frames: int, synthetic: bool) -> int:
    """One read: open the dataset, read one episode, check it is whole; return the episodes seen."""
    from dexshare.datasets.reader import DexshareDataset

    ds = DexshareDataset(root)
    n = ds.num_episodes
    if n == 0:
        return 0
    i = reads_done % n if reads_done % 2 else n - 1
    ep = ds.episode(i, ["action", "episode_index", "frame_index"])
    length = ds.episodes[i].length
    ok = (
        len(ep["action"]) == length
        and (ep["episode_index"] == i).all()
        and (ep["frame_index"] == np.arange(length)).all()
        and len(ds.tasks) >= 1
        and ds.num_frames == sum(e.length for e in ds.episodes)
    )
    if synthetic:
        ok = ok and length == _episode_length(i, frames) and (ep["action"][:, 0] == i).all()
    if not ok:
        raise _TornReadError(f"episode {i} of {n} read inconsistently")
    return n


class _TornReadError(Exception):
    """A read returned data that no committed state holds."""


def _reader_main(root: str, reads: int, frames: int, synthetic: bool) -> None:
    """Reader process: ``reads`` reads of ``root`` (see :func:`_check_read`); prints one JSON line."""
    from collections import Counter

    errors: Counter[str] = Counter()
    seen = [0]
    went_back = 0
    t0 = time.perf_counter()
    for k in range(reads):
        try:
            n = _check_read(root, k, frames, synthetic)
            went_back += n < seen[-1]
            seen.append(max(seen[-1], n))
        except Exception as exc:  # every failure is counted by class: that is the measurement
            errors[type(exc).__name__] += 1
    wall = time.perf_counter() - t0
    row = {"reads": reads, "wall_s": wall, "episodes_seen": seen[-1], "went_back": went_back, "errors": dict(errors)}
    print(json.dumps(row), flush=True)


@click.command("dataset-reads")
@click.option("--reads", default=10000, show_default=True, help="Reads by the reader process.")
@click.option(
    "--writer",
    "writer_kind",
    type=click.Choice(["episodes", "collect"]),
    default="episodes",
    show_default=True,
    help="episodes: a process that reopens the folder and commits synthetic episodes; "
    "collect: `dexshare collect` processes, one after the other.",
)
@click.option("--frames", default=30, show_default=True, help="Frames per synthetic episode (episodes writer).")
@click.option("--per-open", default=3, show_default=True, help="Episodes per writer open (episodes writer).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_dataset_reads(reads: int, writer_kind: str, frames: int, per_open: int, as_json: bool) -> None:
    """Readers during commits: a writer process commits while a reader process reads; errors by class.

    A read opens the dataset and reads one episode, checking that it is whole (episode and frame indices,
    length, and with the episodes writer the values). Goal: no error of any class, no read that goes back
    to fewer episodes, and no writer open refused because of the reader.
    """
    import subprocess
    import sys

    from dexshare.errors import InvalidFieldError

    for name, value, low in (("--reads", reads, 1), ("--frames", frames, 1), ("--per-open", per_open, 1)):
        if value < low:
            raise InvalidFieldError(name, value, f"an integer >= {low}")
    me = "from dexshare.cli import bench_dataset as b; import sys; b."
    with tempfile.TemporaryDirectory() as tmp:
        root, stop = f"{tmp}/ds", f"{tmp}/stop"
        if writer_kind == "episodes":
            cmd = [
                sys.executable,
                "-c",
                me + "_writer_main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))",
            ]
            writer = subprocess.Popen([*cmd, root, stop, str(frames), str(per_open)], stdout=subprocess.PIPE, text=True)
            if writer.stdout is None or not writer.stdout.readline().startswith(
                "COMMITTED"
            ):  # the first commit: the dataset exists
                raise click.ClickException(f"the writer process failed: {writer.communicate()}")
        else:
            writer = subprocess.Popen(
                [sys.executable, "-c", me + "_collect_main(sys.argv[1], sys.argv[2])", root, stop],
                stdout=subprocess.PIPE,
                text=True,
            )
            while not Path(root, "meta", "episodes").exists():
                if writer.poll() is not None:
                    raise click.ClickException(f"the collect writer failed: {writer.communicate()}")
                time.sleep(0.05)
        read = me + "_reader_main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == '1')"
        reader = subprocess.run(
            [sys.executable, "-c", read, root, str(reads), str(frames), "1" if writer_kind == "episodes" else "0"],
            capture_output=True,
            text=True,
            check=False,
        )
        Path(stop).touch()
        w_out, _ = writer.communicate(timeout=600)
        if reader.returncode != 0:
            raise click.ClickException(f"the reader process failed: {reader.stderr[-2000:]}")
        r = json.loads(reader.stdout.strip().splitlines()[-1])
        w = json.loads(w_out.strip().splitlines()[-1])
        from dexshare.datasets.reader import DexshareDataset

        final = DexshareDataset(root)
        final_ok = final.num_episodes == w["committed"] and final.recovery.clean
    row = {
        "writer": writer_kind,
        "reads": r["reads"],
        "reads_per_s": round(r["reads"] / r["wall_s"], 1),
        "reader_errors": r["errors"],
        "reads_that_went_back": r["went_back"],
        "episodes_seen_by_reader": r["episodes_seen"],
        "writer_opens": w["opens"],
        "episodes_committed": w["committed"],
        "writer_errors": w["errors"],
        "final_dataset_ok": final_ok,
        "total_errors": sum(r["errors"].values()) + r["went_back"] + sum(w["errors"].values()) + (not final_ok),
    }
    if as_json:
        print_json(row)
    else:
        click.echo(" ".join(f"{k}={v}" for k, v in row.items()))


def _collect_main(root: str, stop: str) -> None:
    """Writer process of ``--writer collect``: ``dexshare collect`` runs of 2 episodes until ``stop`` exists."""
    import subprocess
    import sys
    from collections import Counter

    errors: Counter[str] = Counter()
    opens = committed = 0
    k = 0
    while not Path(stop).exists():
        cmd = [sys.executable, "-m", "dexshare.cli", "collect", "--task", "gripper_drawer", "--operator", "expert"]
        cmd += ["--episodes", "2", "--round", str(k), "--seed", str(2 * k), "--out", root, "--json"]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        k += 1
        if proc.returncode == 0:
            opens += 1
            committed += json.loads(proc.stdout.strip().splitlines()[-1])["episodes"]
        else:
            tail = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}"
            errors[tail.split(":")[1].strip() if tail.startswith("Error:") else tail[-80:]] += 1
    print(json.dumps({"opens": opens, "committed": committed, "errors": dict(errors)}), flush=True)
