"""Load a dexshare-written dataset with the real ``lerobot`` package and compare it with the expected values.

Runs in the separate lerobot environment (``make test-lerobot`` creates ``.venv-lerobot``), not in ``.venv``:

    .venv-lerobot/bin/python tests/lerobot_check.py DATASET_ROOT EXPECTED.npz [--append]

EXPECTED.npz holds, for every frame in dataset order, the arrays the dexshare writer was given
(``<feature>`` keys) plus ``episode_lengths``, ``tasks`` and ``fps``. The script checks lerobot's metadata
(codebase version, totals, fps, features, tasks, stats), then every frame of ``LeRobotDataset.__getitem__``
against EXPECTED, then that ``delta_timestamps`` windows stay inside episodes. With ``--append`` it also
records one episode with lerobot's own writer into the same folder (the reverse direction: dexshare's test
then reads it back). Prints one JSON line; exits non-zero on any mismatch.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path


def _torchvision_without_cuda_ops() -> None:
    """Let ``import torchvision`` succeed with the CPU-only torch wheel.

    PyPI's Linux torchvision wheels link their C++ ops against CUDA torch (libtorch_cuda.so), which the CPU
    torch 2.13 wheel lacks, so ``torchvision._C`` cannot load; torchvision is built to run without it
    (``extension._has_ops() is False``), except that ``_meta_registrations`` registers fake kernels for the
    ``torchvision::nms`` / ``qnms`` operator schemas unconditionally. Declaring those two schemas lets the
    import finish. No torchvision op is called when loading a dataset without images or videos; calling one
    would raise ("no kernel"), never compute a wrong answer.
    """
    import torch

    try:
        import torchvision

        del torchvision
        return
    except RuntimeError:
        for name in [m for m in sys.modules if m.startswith("torchvision")]:
            del sys.modules[name]
    lib = torch.library.Library("torchvision", "DEF")  # kept alive for the process
    lib.define("nms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
    lib.define("qnms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
    globals()["_TORCHVISION_LIB"] = lib
    import torchvision  # noqa: F401


def main(argv: list[str]) -> int:
    root = Path(argv[1])
    expected_path = Path(argv[2])
    append = "--append" in argv[3:]
    import os

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("HF_DATASETS_CACHE", tempfile.mkdtemp(prefix="hf-datasets-"))
    import numpy as np

    _torchvision_without_cuda_ops()
    import lerobot
    from lerobot.datasets.lerobot_dataset import CODEBASE_VERSION, LeRobotDataset, LeRobotDatasetMetadata

    exp = np.load(expected_path, allow_pickle=False)
    lengths = exp["episode_lengths"].astype(int)
    n_frames = int(lengths.sum())
    failures: list[str] = []

    def check(cond: bool, what: str) -> None:
        if not cond:
            failures.append(what)

    meta = LeRobotDatasetMetadata("dexshare/check", root=root)
    check(meta.info["codebase_version"] == CODEBASE_VERSION == "v3.0", f"codebase_version {meta.info}")
    check(meta.total_episodes == len(lengths), f"total_episodes {meta.total_episodes} != {len(lengths)}")
    check(meta.total_frames == n_frames, f"total_frames {meta.total_frames} != {n_frames}")
    check(meta.fps == int(exp["fps"]), f"fps {meta.fps}")
    check(list(meta.tasks.index) == list(exp["tasks"]), f"tasks {list(meta.tasks.index)}")
    check(len(meta.episodes) == len(lengths), "meta.episodes rows")
    check([int(x) for x in meta.episodes["length"]] == lengths.tolist(), "episode lengths")
    for key in ("success", "mode", "operator", "round"):
        check(key in meta.episodes.column_names, f"episodes column {key} missing")

    ds = LeRobotDataset("dexshare/check", root=root)
    check(len(ds) == n_frames, f"len(ds) {len(ds)} != {n_frames}")
    check(ds.num_episodes == len(lengths), "num_episodes")
    features = [k for k in exp.files if k not in ("episode_lengths", "tasks", "fps", "task_of_episode")]
    worst = 0.0
    ep_of_frame = np.repeat(np.arange(len(lengths)), lengths)
    frame_in_ep = np.concatenate([np.arange(n) for n in lengths])
    for i in range(n_frames):
        item = ds[i]
        check(int(item["index"]) == i, f"frame {i}: index {item['index']}")
        check(int(item["episode_index"]) == ep_of_frame[i], f"frame {i}: episode_index")
        check(int(item["frame_index"]) == frame_in_ep[i], f"frame {i}: frame_index")
        check(item["task"] == str(exp["task_of_episode"][ep_of_frame[i]]), f"frame {i}: task {item['task']}")
        for name in features:
            got = item[name].numpy().astype(np.float64).reshape(-1)
            want = exp[name][i].astype(np.float64).reshape(-1)
            same_nan = np.array_equal(np.isnan(got), np.isnan(want))
            check(same_nan, f"frame {i}: {name} NaN pattern")
            if same_nan and np.isfinite(want).any():
                worst = max(worst, float(np.abs(got - want)[np.isfinite(want)].max()))
    check(worst < 1e-6, f"max |lerobot - written| = {worst}")
    for name in ("action", "observation.state"):
        stats = meta.stats[name]
        allv = exp[name].astype(np.float64)
        check(np.allclose(stats["mean"], allv.mean(axis=0), atol=1e-5), f"stats {name} mean")
        check(np.allclose(stats["std"], allv.std(axis=0), atol=1e-5), f"stats {name} std")
        check(np.allclose(stats["min"], allv.min(axis=0), atol=1e-6), f"stats {name} min")
        check(int(stats["count"][0]) == n_frames, f"stats {name} count")

    # delta_timestamps: windows are clamped to the episode, padding flags mark the outside.
    fps = int(exp["fps"])
    wds = LeRobotDataset("dexshare/check", root=root, delta_timestamps={"action": [-1 / fps, 0.0, 1 / fps]})
    first = wds[0]
    check(bool(first["action_is_pad"][0]) and not bool(first["action_is_pad"][1]), "delta window padding")
    check(np.allclose(first["action"][1].numpy(), exp["action"][0], atol=1e-6), "delta window value")

    appended = None
    if append:
        # lerobot's own writer appends one episode to the dexshare-written folder.
        ads = LeRobotDataset("dexshare/check", root=root)
        rng = np.random.default_rng(7)
        frames = []
        for _t in range(5):
            frame = {"task": "appended by lerobot"}
            for name, ft in ads.features.items():
                if name in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
                    continue
                frame[name] = rng.normal(size=tuple(ft["shape"])).astype(ft["dtype"])
            frames.append(frame)
            ads.add_frame(frame)
        ads.save_episode()
        ads.finalize()
        appended = {k: [f[k].tolist() for f in frames] for k in frames[0] if k != "task"}
        Path(argv[2]).with_suffix(".appended.json").write_text(json.dumps(appended))

    print(
        json.dumps(
            {
                "lerobot_version": lerobot.__version__,
                "codebase_version": meta.info["codebase_version"],
                "episodes": ds.num_episodes,
                "frames": len(ds),
                "max_abs_diff": worst,
                "appended_with_lerobot": appended is not None,
                "failures": failures[:20],
                "ok": not failures,
            }
        )
    )
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
