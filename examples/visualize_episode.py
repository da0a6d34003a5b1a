"""Render an episode of human-only vs shared-control hands to a self-contained HTML page (meshcat timeline).

    python examples/visualize_episode.py [OUT.html] [--robot allegro_right]

The episode here is dexshare's built-in *synthetic* reach-and-grasp (no recorded data needed); with a recorded
episode, pass its arrays to `render_episode` the same way: q_human, q_shared (T, nq), keypoints (T, 21, 3),
wrist poses (T, 4, 4) and per-frame task objects.
"""

import argparse

import numpy as np

import dexshare
from dexshare.viz import render_episode, synthetic_grasp_episode

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("out", nargs="?", default="episode.html")
parser.add_argument("--robot", default="allegro_right")
parser.add_argument("--frames", type=int, default=60)
args = parser.parse_args()

robot = dexshare.load_robot(args.robot)
episode = synthetic_grasp_episode(robot, n_frames=args.frames, gamma=0.5)
frames = episode.frames

result = render_episode(
    robot,
    q_human=np.stack([f.q_human for f in frames]),
    q_shared=np.stack([f.q_shared for f in frames]),
    keypoints=np.stack([f.keypoints for f in frames]),
    T_world_wrist=np.stack([f.T_world_wrist for f in frames]),
    T_world_wrist_shared=np.stack([f.T_world_wrist_shared for f in frames]),
    objects=[f.objects for f in frames],
    html=args.out,
    caption=episode.description,
)
rec = result.recording
print(f"wrote {result.path} ({result.html_bytes / 1e6:.1f} MB): {rec.n_frames} frames at {rec.fps:g} Hz")
print("open it in a browser; the timeline is under Open Controls > Animations")
