"""``dexshare bench lerobot``: the LeRobot teleoperator's ``get_action`` rate beside the video pipeline's, same run.

- ``fps_pipeline``: ``dexshare bench video``'s pipeline pass (:func:`dexshare.cli.bench_video.pipeline_pass`):
  frames / wall time of decode + MediaPipe + filter + retarget + guard over the video.
- ``get_action_hz``: ``get_action()`` calls / wall time of the ``dexshare_hand`` teleoperator
  (``lerobot_teleoperator_dexshare``) on the same video and robot, from the first call to the last; ``connect()``
  (model loading and the first frame, which it reads to check the source) is not timed.
- ``ratio`` = best ``get_action_hz`` / best ``fps_pipeline``; ``--repeats`` alternates the two passes (pipeline
  first in even repeats, teleoperator first in odd ones); ``ratio_per_repeat`` pairs the two passes of each repeat,
  ``ratio_median`` is their median (the upper one of an even count).

Needs lerobot 0.4.4 and the plugin (``.venv-lerobot``, built by ``make test-lerobot``): run it as
``.venv-lerobot/bin/dexshare bench lerobot --json``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json
from dexshare.cli.teleop import video_option


def teleop_pass(video: str, robot: str, model: str | None, frames: int | None) -> dict[str, Any]:
    """``get_action`` calls per second of the LeRobot teleoperator over the video (or its first ``frames``)."""
    try:
        from lerobot_teleoperator_dexshare import DexshareHand, DexshareHandConfig
    except ImportError as exc:
        from dexshare.errors import MissingDependencyError

        raise MissingDependencyError(
            "lerobot_teleoperator_dexshare",
            f"{exc}; install lerobot 0.4.4 and `pip install --no-deps -e integrations/lerobot/"
            "lerobot_teleoperator_dexshare` (make test-lerobot builds .venv-lerobot with both)",
        ) from None
    teleop = DexshareHand(DexshareHandConfig(source=video, robot=robot, model=model))
    teleop.connect()
    n = detected = 0
    try:
        t0 = time.perf_counter()
        while frames is None or n < frames:
            action = teleop.get_action()
            if action.info.get("source_ended"):
                break
            n += 1
            detected += bool(action.info["detected"])
        wall = time.perf_counter() - t0
    finally:
        teleop.disconnect()
    return {"calls": n, "hz": n / wall if wall > 0 else 0.0, "detected": detected}


@click.command("lerobot")
@video_option("The video (the shared recording by default).")
@click.option("--robot", default="allegro_right", show_default=True, help="Robot to retarget to.")
@click.option("--model", default=None, help="hand_landmarker.task (else $DEXSHARE_HAND_MODEL, then the cache).")
@click.option("--max-frames", default=None, type=int, help="Only the first N frames.")
@click.option("--repeats", default=1, show_default=True, help="Alternate the two passes; best of each.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_lerobot(video: Path, robot: str, model: str | None, max_frames: int | None, repeats: int,
                  as_json: bool) -> None:  # fmt: skip
    """The LeRobot teleoperator's get_action rate vs the video pipeline's rate, in the same run."""
    from dexshare.cli.bench_video import pipeline_pass

    one_core()
    best_pipe: dict[str, Any] = {}
    best_teleop: dict[str, Any] = {}
    per_repeat = []
    for i in range(max(1, repeats)):
        if i % 2 == 0:  # alternate the order: a machine whose load changes favours neither pass
            pipe = pipeline_pass(str(video), robot, None, model, max_frames)
            tele = teleop_pass(str(video), robot, model, max_frames)
        else:
            tele = teleop_pass(str(video), robot, model, max_frames)
            pipe = pipeline_pass(str(video), robot, None, model, max_frames)
        per_repeat.append(round(tele["hz"] / float(pipe["fps"]), 3) if pipe["fps"] else 0.0)
        best_pipe = pipe if not best_pipe or pipe["fps"] > best_pipe["fps"] else best_pipe
        best_teleop = tele if not best_teleop or tele["hz"] > best_teleop["hz"] else best_teleop
    fps = float(best_pipe["fps"])
    row = {
        "video": os.path.basename(video),
        "robot": robot,
        "frames": int(best_pipe["frames"]),
        "get_action_calls": int(best_teleop["calls"]),
        "fps_pipeline": round(fps, 2),
        "get_action_hz": round(float(best_teleop["hz"]), 2),
        "ratio": round(float(best_teleop["hz"]) / fps, 3) if fps else 0.0,
        "ratio_per_repeat": per_repeat,
        "ratio_median": round(float(sorted(per_repeat)[len(per_repeat) // 2]), 3),
        "detected_pipeline": int(best_pipe["detected"]),
        "detected_get_action": int(best_teleop["detected"]),
        "repeats": max(1, repeats),
        "cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
    }
    if as_json:
        print_json(row)
    else:
        click.echo(
            f"get_action {row['get_action_hz']} Hz vs pipeline {row['fps_pipeline']} fps (x{row['ratio']}) "
            f"over {row['frames']} frames"
        )
