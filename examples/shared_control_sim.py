"""A shared-control episode in MuJoCo: a simulated human, a quickly trained diffusion agent, the diffusion blender.

    python examples/shared_control_sim.py [--task hand_pick_place] [--gamma 0.3|auto] [--html episode.html]

The human is dexshare's ``SimulatedHuman``: the task's scripted expert performed by a simulated hand seen by a
camera with the vision noise measured on the real video, retargeted by the SDK. The agent is a DiffusionAgent
trained for a few hundred steps on a few scripted-expert demonstrations (seconds, so it has learnt the gist, not
the task). Each step: a_h from the human, a_s = DiffusionBlender.blend(a_h, obs, γ), the task steps with a_s.
``--html`` writes the episode as a page: white = the human's action, cyan = the executed one.
"""

import argparse

import numpy as np

from dexshare.blend import AdaptiveRatio, DiffusionBlender, FixedRatio
from dexshare.learn.quick_agent import train_quick_agent
from dexshare.operators.human import SimulatedHuman
from dexshare.retarget.wrist import apply_delta
from dexshare.sim import make
from dexshare.viz import ViewFrame, task_objects

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--task", default="hand_pick_place")
parser.add_argument("--gamma", default="0.3", help="a number in [0, 1] or 'auto'")
parser.add_argument("--demos", type=int, default=3)
parser.add_argument("--train-steps", type=int, default=400)
parser.add_argument("--steps", type=int, default=200, help="control steps of the episode (the task's horizon)")
parser.add_argument("--seed", type=int, default=7)
parser.add_argument("--html", default=None)
args = parser.parse_args()

quick = train_quick_agent(make(args.task), episodes=args.demos, steps=args.train_steps)
print(quick.describe())

task = make(args.task, horizon=args.steps)
human = SimulatedHuman(task, skill="expert", noise="calibrated", seed=args.seed)
blender = DiffusionBlender(quick.agent)
scale = np.maximum(quick.agent.action_norm.scale, 1e-6)
ratio = AdaptiveRatio(0.5, scale=scale) if args.gamma == "auto" else FixedRatio(float(args.gamma))

obs, info = task.reset(args.seed)
human.reset(args.seed)
view_frames, gammas, lost = [], [], 0
while True:
    out = human.act(obs, info)  # a_h and the camera's keypoints (None when the hand was not seen)
    res = blender.blend(out.action, obs, ratio.gamma, rng=len(gammas))
    T_human = apply_delta(info["T_world_wrist_cmd"], out.action[:6])  # where a_h alone takes the wrist command
    obs, _, terminated, truncated, info = task.step(res.action)
    ratio.update(out.action, res.action)
    gammas.append(res.gamma)
    lost += int(out.hand_keypoints is None)
    if args.html:
        view_frames.append(ViewFrame(out.action[6:], info["fingers_cmd"], out.hand_keypoints, T_human,
                                     info["T_world_wrist"], task_objects(task).objects))  # fmt: skip
    if terminated or truncated:
        break
print(f"{task.name}: {len(gammas)} steps, success={info['success']}, mean effective gamma {np.mean(gammas):.3f} "
      f"(K = {blender.steps} denoising steps), {lost} frames without a hand")  # fmt: skip

if args.html:
    from dexshare.robot import load_robot
    from dexshare.viz import HandView, ViewConfig
    from dexshare.viz.demo import episode_framing, recentre

    robot = load_robot(task.spec.robot)
    spacing, centre, distance = episode_framing(robot, view_frames)  # white left, cyan right while they move
    view = HandView(robot, ViewConfig(spacing=spacing, camera_distance=distance, fps=task.spec.control_hz))
    view.record(recentre(view_frames, centre))  # drawn around the hands' mean position
    view.set_camera(target=np.zeros(3))
    page = view.to_html(args.html, caption=f"{task.name}: SimulatedHuman's action (white) vs diffusion-blended (cyan)")
    print(f"wrote {page}")
