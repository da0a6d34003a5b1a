"""``dexshare retarget`` (a video, a camera or keypoints -> robot joints, streamed to Parquet); ``dexshare models``.

One Parquet row per frame (row groups of ``--batch`` rows, written as they fill, so memory stays constant):

| column | type | meaning |
|---|---|---|
| ``frame`` | int64 | frame index in the source |
| ``timestamp`` | float64 | [s] |
| ``detected`` | bool | a hand was found |
| ``q`` | list<float64> | the commanded joints (``robot.joint_names`` order; held while the hand is lost) |
| ``keypoints`` | list<float64> | the filtered keypoints retargeted (63: canonical wrist frame [m], 21x3 |
|  |  | row-major); null without a hand |
| ``error`` | float64 | mean per-target retargeting error [m]; null without a hand |
| ``action`` | list<float64> | the action of README "Conventions" |
| ``tracking_lost`` | bool | the command is held (no hand) |
| ``degenerate`` | bool | the frame's keypoints are no hand (e.g. all zeros): not retargeted, the command held |

The file's schema metadata holds the robot, method, joint names and source. The arguments and the output's
folder are checked before anything is read or computed (a negative ``--max-frames``, a read-only output
folder raise a named error). The file is written as
``OUT.partial`` and renamed at the end (also after Ctrl-C on a camera, with the frames so far); an error
(an unreadable frame, a truncated video) removes it and is reported.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, print_json
from dexshare.paths import check_output_writable

COLUMNS = ("frame", "timestamp", "detected", "q", "keypoints", "error", "action", "tracking_lost", "degenerate")


def _columns() -> dict[str, list[Any]]:
    return {k: [] for k in COLUMNS}


def _schema(metadata: dict[str, str]) -> Any:
    from dexshare.extras import require

    pa = require("pyarrow", extra="datasets")

    return pa.schema(
        [
            ("frame", pa.int64()),
            ("timestamp", pa.float64()),
            ("detected", pa.bool_()),
            ("q", pa.list_(pa.float64())),
            ("keypoints", pa.list_(pa.float64())),
            ("error", pa.float64()),
            ("action", pa.list_(pa.float64())),
            ("tracking_lost", pa.bool_()),
            ("degenerate", pa.bool_()),
        ],
        metadata=metadata,
    )


def open_frames(
    input_: str, *, side: str, fps: float, model: str | None, mirrored_input: bool, max_frames: int | None
) -> tuple[Any, Any, int | None]:
    """``(frames iterator, estimator or None, total frames or None)`` for a .npy, a video, a folder or a camera."""
    from dexshare.retarget.pipeline import keypoint_frames

    if input_.lower().endswith(".npy"):
        from dexshare.errors import VideoSourceError

        if not Path(input_).is_file():
            from dexshare.paths import special_file_kind

            kind = special_file_kind(input_)
            raise VideoSourceError(
                input_,
                (f"is {kind}, not a regular .npy file" if kind else "no such .npy file")
                + "; valid inputs: a video, a camera index, a folder, an .npy",
            )
        try:
            arr = np.load(input_, mmap_mode="r")
        except (ValueError, OSError) as exc:
            raise VideoSourceError(input_, f"cannot be read as a NumPy array ({exc})", frame=0) from None
        if max_frames is not None:
            arr = arr[:max_frames]
        return keypoint_frames(arr, side=side, fps=fps), None, int(arr.shape[0]) if arr.ndim == 3 else None
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.hand.sources import classify_source

    kind, location = classify_source(input_)
    total: int | None = None
    if kind == "video":
        from dexshare.extras import require

        cv2 = require("cv2", extra="vision")

        cap = cv2.VideoCapture(str(location))
        total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or None
        cap.release()
    elif kind == "images":
        from dexshare.hand.sources import IMAGE_SUFFIXES

        total = sum(1 for p in Path(location).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if total is not None and max_frames is not None:
        total = min(total, max_frames)
    est = MediaPipeHandEstimator(
        int(location) if kind == "camera" else input_,
        model_path=model,
        mirrored_input=mirrored_input,
        fps=fps,
        max_frames=max_frames,
    )
    return est.frames(), est, total


@click.command("retarget")
@click.argument("input_", metavar="INPUT")
@click.option("--robot", "robot_name", required=True, help="Robot name (dexshare robots) or robot.yaml path.")
@click.option("--method", default=None, help="vector, position, dexpilot (hands), gripper, arm; default by kind.")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False), help="Output .parquet file.")
@click.option("--model", default=None, help="hand_landmarker.task (else $DEXSHARE_HAND_MODEL, then the cache).")
@click.option(
    "--side",
    type=click.Choice(["right", "left"]),
    default="right",
    show_default=True,
    help="Hand side of an .npy input's keypoints.",
)
@click.option("--fps", default=30.0, show_default=True, help="Frame rate for .npy inputs and image folders [Hz].")
@click.option("--mirror", is_flag=True, help="Mirror the other hand's keypoints onto the robot's side.")
@click.option("--mirrored-input", is_flag=True, help="Frames are mirror images (selfie view).")
@click.option(
    "--filter",
    "kp_filter",
    type=click.Choice(["one_euro", "low_pass", "none"]),
    default="one_euro",
    show_default=True,
    help="Keypoint filter.",
)
@click.option("--batch", default=256, show_default=True, help="Rows per Parquet row group.")
@click.option("--max-frames", default=None, type=int, help="Stop after this many frames.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="tqdm progress bar on stderr.")
@click.option("--json", "as_json", is_flag=True, help="Print a one-line JSON summary.")
@dexshare_errors
def retarget(
    input_: str,
    robot_name: str,
    method: str | None,
    out: str,
    model: str | None,
    side: str,
    fps: float,
    mirror: bool,
    mirrored_input: bool,
    kp_filter: str,
    batch: int,
    max_frames: int | None,
    progress: bool,
    as_json: bool,
) -> None:
    """Retarget INPUT (a video file, a camera index, a folder of images, or an (N, 21, 3) .npy) to robot joints.

    Streams one Parquet row per frame: frame, timestamp, detected, q, keypoints, error, action, tracking_lost,
    degenerate.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq
    from tqdm import tqdm

    from dexshare.errors import InvalidFieldError
    from dexshare.retarget import load_retargeter
    from dexshare.retarget.pipeline import PipelineConfig, RetargetPipeline

    if batch < 1:
        raise InvalidFieldError("batch", batch, "an integer >= 1")
    if max_frames is not None and max_frames < 0:
        raise InvalidFieldError("max-frames", max_frames, "an integer >= 0 (frames from the start of INPUT)")
    if not (math.isfinite(fps) and fps > 0):
        raise InvalidFieldError("fps", fps, "a positive frame rate [Hz]")
    out_path = check_output_writable(out, what="retarget output")
    rt = load_retargeter(robot_name, method, mirror=mirror)
    pipe = RetargetPipeline(rt, PipelineConfig(keypoint_filter=kp_filter))
    frames, estimator, total = open_frames(
        input_, side=side, fps=fps, model=model, mirrored_input=mirrored_input, max_frames=max_frames
    )
    out_path.parent.mkdir(parents=True, exist_ok=True)
    partial = out_path.with_name(out_path.name + ".partial")
    meta = {
        "robot": rt.robot.name,
        "method": rt.method,
        "joint_names": json.dumps(list(rt.robot.joint_names)),
        "source": os.fspath(input_),
        "keypoints": "canonical wrist frame [m], 21x3 row-major",
    }
    schema = _schema(meta)
    cols = _columns()
    n = detected = degenerate = 0
    interrupted = False

    def flush(writer: Any) -> None:
        if cols["frame"]:
            writer.write_table(pa.Table.from_pydict(cols, schema=schema))
            for v in cols.values():
                v.clear()

    writer = pq.ParquetWriter(str(partial), schema)
    try:
        with tqdm(total=total, unit="frame", disable=not progress, desc=f"retarget -> {rt.robot.name}") as bar:
            try:
                for step in pipe.run(frames, overlap=estimator is not None):
                    cols["frame"].append(step.frame)
                    cols["timestamp"].append(float(step.timestamp))
                    cols["detected"].append(step.detected)
                    cols["q"].append(step.q.tolist())
                    cols["keypoints"].append(None if step.keypoints is None else step.keypoints.ravel().tolist())
                    cols["error"].append(step.error)
                    cols["action"].append(step.action.tolist())
                    cols["tracking_lost"].append(bool(step.info.get("tracking_lost", False)))
                    cols["degenerate"].append(bool(step.info.get("degenerate", False)))
                    degenerate += bool(step.info.get("degenerate", False))
                    n += 1
                    detected += step.detected
                    bar.update(1)
                    if len(cols["frame"]) >= batch:
                        flush(writer)
            except KeyboardInterrupt:
                interrupted = True
        flush(writer)
    except BaseException:
        writer.close()
        partial.unlink(missing_ok=True)  # an error (bad frame, truncated video) leaves no half-written file
        raise
    finally:
        if estimator is not None:
            estimator.close()
    writer.close()
    os.replace(partial, out_path)
    summary = {
        "out": str(out_path),
        "robot": rt.robot.name,
        "method": rt.method,
        "frames": n,
        "detected": detected,
        "detected_ratio": detected / n if n else 0.0,
        "degenerate": degenerate,
        "interrupted": interrupted,
    }
    if as_json:
        print_json(summary)
    else:
        flagged = f", {degenerate} degenerate (held, not retargeted)" if degenerate else ""
        click.echo(
            f"{n} frames ({detected} with a hand{flagged}) -> {out_path}" + (" (interrupted)" if interrupted else "")
        )


# -------------------------------------------------------------------------------------------------- models
@click.group("models")
def models() -> None:
    """The MediaPipe hand model: where it is found, and downloading it into the user cache."""


@models.command("download")
@click.option("--dest", default=None, type=click.Path(dir_okay=False), help="Where to write (default: user cache).")
@click.option("--url", default=None, help="Source URL (default: Google's official float16/1 bundle).")
@click.option("--sha256", "sha256", default=None, help="Expected SHA-256 (default: that of the official bundle).")
@click.option("--force", is_flag=True, help="Download even if a verified copy exists.")
@click.option("--timeout", default=60.0, show_default=True, help="Network timeout [s].")
@dexshare_errors
def models_download(dest: str | None, url: str | None, sha256: str | None, force: bool, timeout: float) -> None:
    """Download hand_landmarker.task into the user cache and verify its SHA-256."""
    from dexshare.hand.model_bundle import HAND_MODEL_SHA256, HAND_MODEL_URL, download_hand_model

    path = download_hand_model(
        dest, url=url or HAND_MODEL_URL, sha256=sha256 or HAND_MODEL_SHA256, timeout_s=timeout, force=force
    )
    click.echo(str(path))


@models.command("path")
@click.option("--model", default=None, help="An explicit path to check first.")
@dexshare_errors
def models_path(model: str | None) -> None:
    """Print the hand model that would be used (explicit path > $DEXSHARE_HAND_MODEL > user cache)."""
    from dexshare.hand.model_bundle import find_hand_model

    click.echo(str(find_hand_model(model)))
