"""Plug dexshare's estimator, retargeter and blender into your own robot loop, with your own ``step()``.

    python examples/custom_rig.py --source VIDEO|CAMERA_INDEX [--model hand_landmarker.task] [--frames 120]

``MyHand`` below stands for your robot: anything with a state and a ``step(action)``; it is not a dexshare Task.
Here it is a kinematic Allegro hand on a free wrist that integrates the actions itself (``p' = p + dp``,
``R' = exp([dr]x) R``, fingers set directly), refusing nothing silently: out-of-limit fingers are clipped *and*
counted. The script runs the camera twice over the same frames:

1. the human alone (γ = 0), logging (state, a_h) pairs of your rig;
2. a small BC agent fitted on that log in a few seconds shares control through ``LinearBlender`` at γ = 0.3.
"""

import argparse

import numpy as np

import dexshare
from dexshare.agents import BCAgent, BCConfig
from dexshare.blend import FixedRatio, LinearBlender
from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
from dexshare.retarget import load_retargeter
from dexshare.retarget.pipeline import RetargetPipeline
from dexshare.retarget.wrist import apply_delta, rotvec
from dexshare.teleop import FRONT_CAMERA


class MyHand:
    """Your robot: a state vector and ``step(action)`` with the dexshare hand action [dp, dr, q_fingers (16)]."""

    def __init__(self, robot):
        self.robot = robot
        self.T_world_wrist = np.eye(4)
        self.q = robot.neutral()
        self.clipped_steps = 0

    def state(self):
        return np.concatenate([self.T_world_wrist[:3, 3], rotvec(self.T_world_wrist[:3, :3]), self.q])

    def step(self, action):
        self.T_world_wrist = apply_delta(self.T_world_wrist, action[:6])
        q = np.clip(action[6:], self.robot.lower, self.robot.upper)
        self.clipped_steps += int(not np.array_equal(q, action[6:]))
        self.q = q
        return self.state()


def run(frames, blender, ratio):
    robot = dexshare.load_robot("allegro_right")
    rig = MyHand(robot)
    pipeline = RetargetPipeline(load_retargeter(robot, R_world_ref=FRONT_CAMERA))
    log_s, log_a, held = [], [], 0
    for frame in frames:
        step = pipeline.step(frame)  # filtered, retargeted; a lost hand holds the last command (zero wrist delta)
        s = rig.state()
        if step.detected:
            a = blender.blend(step.action, s, ratio.gamma).action if blender else step.action
        else:
            a, held = step.action, held + 1  # nothing moves the rig while the operator is not seen
        log_s.append(s)
        log_a.append(step.action)
        rig.step(a)
    return rig, np.array(log_s), np.array(log_a), held


parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--source", required=True, help="a video file or a camera index")
parser.add_argument("--model", default=None, help="hand_landmarker.task (default: dexshare's lookup)")
parser.add_argument("--frames", type=int, default=120)
args = parser.parse_args()

with MediaPipeHandEstimator(args.source, model_path=args.model, max_frames=args.frames) as estimator:
    frames = list(estimator.frames())  # a live loop would iterate estimator.frames() directly
detected = sum(f.detected for f in frames)
rig, states, actions, held = run(frames, None, None)
print(f"human alone: {len(frames)} frames ({detected} with a hand, {held} held), wrist moved "
      f"{np.linalg.norm(rig.T_world_wrist[:3, 3]):.3f} m, fingers clipped on {rig.clipped_steps} steps")  # fmt: skip

agent = BCAgent(BCConfig(hidden=64, steps=300, warmup_steps=20))
fit = agent.fit(states, actions)
rig2, _, _, _ = run(frames, LinearBlender(agent), FixedRatio(0.3))
gap = np.linalg.norm(rig2.T_world_wrist[:3, 3] - rig.T_world_wrist[:3, 3])
print(f"BC agent: {fit.steps} steps in {fit.wall_s:.1f} s, loss {fit.loss_first:.3f} -> {fit.loss_last:.3f}")
print(f"shared (gamma 0.3): final wrist {gap:.3f} m from the human-alone run, fingers clipped on "
      f"{rig2.clipped_steps} steps")  # fmt: skip
