"""Retarget a recorded hand video onto a robot: MediaPipe -> One-Euro filter -> retargeting -> tracking guard.

    python examples/retarget_video.py [VIDEO] [--robot allegro_right] [--max-frames N]

VIDEO defaults to the project's recording, ../shared/data/human_hand_video.mp4; the hand model is found by
explicit path (--model), $DEXSHARE_HAND_MODEL, the user cache (`dexshare models download`), or here the shared copy.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import dexshare

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("video", nargs="?", default=str(SHARED / "data" / "human_hand_video.mp4"))
    parser.add_argument("--robot", default="allegro_right")
    parser.add_argument("--method", default=None)
    parser.add_argument("--model", default=None)
    parser.add_argument("--max-frames", type=int, default=None)
    args = parser.parse_args()
    model = args.model
    if model is None and (SHARED / "models" / "hand_landmarker.task").is_file():
        model = str(SHARED / "models" / "hand_landmarker.task")

    pipeline = dexshare.RetargetPipeline(dexshare.load_retargeter(args.robot, args.method))
    robot = pipeline.retargeter.robot
    qs, detected = [], 0
    with dexshare.MediaPipeHandEstimator(args.video, model_path=model, max_frames=args.max_frames) as estimator:
        for step in pipeline.run(estimator.frames(), overlap=True):
            qs.append(step.q)
            detected += step.detected
    q = np.array(qs)
    steps = np.abs(np.diff(q, axis=0)).max(axis=1) if len(q) > 1 else np.zeros(1)
    method = pipeline.retargeter.method
    print(f"{len(q)} frames, {detected} with a hand ({detected / len(q):.1%}), robot {robot.name} ({method})")
    print(f"joints within limits on every frame: {all(robot.within_limits(x, tol=0.0) for x in q)}")
    print(f"largest joint step between frames: {steps.max():.3f} rad; median {np.median(steps):.3f} rad")
    print("last q:", np.round(q[-1], 3).tolist())


if __name__ == "__main__":
    main()
