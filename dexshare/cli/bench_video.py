"""``dexshare bench video``: MediaPipe alone vs the whole pipeline on the same video frames, in the same run.

- ``fps_raw_mediapipe``: frames / time spent inside MediaPipe's detection alone (a fresh landmarker, the frames
  decoded beforehand one at a time, decoding not timed), the faster of two ways of calling it, each measured:
  ``fps_raw_public_api`` (the public ``HandLandmarker.detect_for_video``) and ``fps_raw_direct`` (the same C
  function and result conversion without mediapipe's thread dispatcher, as the estimator calls it:
  ``dexshare.hand.mediapipe_estimator.DirectDetect``).
- ``fps_pipeline``: frames / wall time of decode (a background thread) + MediaPipe inference (a second one) +
  keypoint conversion, filter, retarget and guard (the consuming threads), from the first frame asked for to the
  last step (model loading not counted).
- ``detected_ratio``: frames with a hand in the pipeline pass.
- ``detect_fps_in_pipeline``: frames / time inside ``detect_for_video`` during the pipeline pass (below
  ``fps_raw_mediapipe`` when decoding competes with inference for the cores); ``fps_decode``: frames / time of
  decoding + colour conversion alone (raw pass).

``--repeats`` alternates the raw passes and the pipeline pass and reports the best of each (other processes on
the machine slow any pass at random), ``ratio`` = best pipeline / best raw, and ``ratio_per_repeat`` (each
pipeline pass over the faster raw pass just before it). BLAS is held to one thread (``one_core``); MediaPipe's
own inference threads and the decoder thread are not restricted (the pipeline's point is to overlap decoding
with inference).
"""

from __future__ import annotations

import os
import time

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json


def raw_pass(video: str, model: str | None, max_frames: int | None, public: bool = False) -> tuple[int, float, float]:
    """``(frames, seconds inside detection, seconds decoding)`` for MediaPipe alone on the video's frames.

    ``public=True`` calls the public ``detect_for_video``; else the estimator's direct call (when available).
    """
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.hand.sources import read_video

    est = MediaPipeHandEstimator(None, model_path=model, mode="video")
    if public:
        est.direct = None
    n = 0
    decode_s = 0.0
    frames = read_video(video)
    try:
        while max_frames is None or n < max_frames:
            t0 = time.perf_counter()
            item = next(frames, None)
            decode_s += time.perf_counter() - t0
            if item is None:
                break
            i, t, rgb = item
            est.estimate(rgb, t, i)
            n += 1
    finally:
        frames.close()
        est.close()
    return n, est.detect_seconds, decode_s


def pipeline_pass(
    video: str, robot: str, method: str | None, model: str | None, max_frames: int | None, overlap: bool = True
) -> dict[str, float | int]:
    """Wall-clock frames per second of the whole pipeline, its detected ratio and retarget step times."""
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.retarget import load_retargeter
    from dexshare.retarget.pipeline import RetargetPipeline

    pipe = RetargetPipeline(load_retargeter(robot, method))
    est = MediaPipeHandEstimator(video, model_path=model, max_frames=max_frames)
    n = detected = 0
    try:
        t0 = time.perf_counter()
        for step in pipe.run(est.frames(), overlap=overlap):
            n += 1
            detected += step.detected
        wall = time.perf_counter() - t0
    finally:
        est.close()
    return {
        "frames": n,
        "fps": n / wall if wall > 0 else 0.0,
        "detected": detected,
        "detect_fps_in_pipeline": n / est.detect_seconds if est.detect_seconds > 0 else 0.0,
    }


@click.command("video")
@click.option("--video", required=True, type=click.Path(exists=True, dir_okay=False), help="A video file.")
@click.option("--robot", "robot", required=True, help="Robot to retarget to.")
@click.option("--method", default=None, help="Retargeting method (default by robot kind).")
@click.option("--model", default=None, help="hand_landmarker.task (else $DEXSHARE_HAND_MODEL, then the cache).")
@click.option("--max-frames", default=None, type=int, help="Only the first N frames.")
@click.option("--repeats", default=1, show_default=True, help="Alternate raw/pipeline passes; best of each.")
@click.option(
    "--overlap/--no-overlap",
    default=True,
    show_default=True,
    help="Retarget in this thread while the next frame is estimated in another.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_video(
    video: str,
    robot: str,
    method: str | None,
    model: str | None,
    max_frames: int | None,
    repeats: int,
    overlap: bool,
    as_json: bool,
) -> None:
    """Video pipeline vs MediaPipe alone: fps_raw_mediapipe, fps_pipeline, detected_ratio."""
    one_core()
    best_raw = best_public = best_direct = 0.0
    best: dict[str, float | int] = {}
    frames = 0
    ratios = []
    best_decode = 0.0
    for _ in range(max(1, repeats)):
        frames, public_s, _ = raw_pass(video, model, max_frames, public=True)
        frames, raw_s, decode_s = raw_pass(video, model, max_frames)
        best_decode = max(best_decode, frames / decode_s if decode_s > 0 else 0.0)
        public_fps = frames / public_s if public_s > 0 else 0.0
        direct_fps = frames / raw_s if raw_s > 0 else 0.0
        best_public, best_direct = max(best_public, public_fps), max(best_direct, direct_fps)
        raw_fps = max(public_fps, direct_fps)
        best_raw = max(best_raw, raw_fps)
        run = pipeline_pass(video, robot, method, model, max_frames, overlap)
        ratios.append(round(float(run["fps"]) / raw_fps, 3) if raw_fps else 0.0)
        if not best or run["fps"] > best["fps"]:
            best = run
    row = {
        "video": os.path.basename(video),
        "robot": robot,
        "method": method,
        "frames": frames,
        "fps_raw_mediapipe": round(best_raw, 2),
        "fps_raw_public_api": round(best_public, 2),
        "fps_raw_direct": round(best_direct, 2),
        "fps_pipeline": round(float(best["fps"]), 2),
        "ratio": round(float(best["fps"]) / best_raw, 3) if best_raw else 0.0,
        "ratio_per_repeat": ratios,
        "detected_ratio": round(int(best["detected"]) / int(best["frames"]), 4) if best["frames"] else 0.0,
        "detect_fps_in_pipeline": round(float(best["detect_fps_in_pipeline"]), 2),
        "fps_decode": round(best_decode, 2),
        "overlap": overlap,
        "repeats": max(1, repeats),
        "cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
    }
    if as_json:
        print_json(row)
    else:
        click.echo(
            f"{row['frames']} frames: mediapipe alone {row['fps_raw_mediapipe']} fps, "
            f"pipeline {row['fps_pipeline']} fps (x{row['ratio']}), detected {row['detected_ratio']:.1%}"
        )
