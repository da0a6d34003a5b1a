"""A built-in synthetic grasp episode for ``dexshare viz demo`` (works on a fresh install, no recorded data).

It is *synthetic* and says so: the human hand model (``human_hand`` URDF) closes from open to a power grasp while
its wrist reaches for a cylinder with a small side-to-side wobble; its 21 keypoints come from that model's
forward kinematics. The robot's "human-only" joints follow the same open-to-grasp phase in joint space (no
retargeting solver is involved), and the "shared" hand is the linear mix ``(1 - γ) human + γ expert`` with a
scripted expert that reaches straight and closes earlier. Once the retargeting, blending and simulation layers
are in, the demo records a real shared-control episode instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexshare.errors import InvalidViewInputError
from dexshare.robot import load_robot
from dexshare.robot.model import RobotModel
from dexshare.viz.config import SceneObject
from dexshare.viz.view import ViewFrame


@dataclass(frozen=True)
class SyntheticEpisode:
    """The frames of :func:`synthetic_grasp_episode` and what they are."""

    frames: tuple[ViewFrame, ...]
    gamma: float
    description: str


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _grasp_q(robot: RobotModel) -> np.ndarray:
    """A power-grasp-like joint vector: flexion joints at 70 % of their upper limit, others at neutral."""
    neutral = robot.neutral()
    flexing = robot.upper > 1.0  # abduction joints have small ranges (< 1 rad); flexion joints large ones
    return np.where(flexing, np.clip(0.7 * robot.upper, robot.lower, robot.upper), neutral)


def synthetic_grasp_episode(robot: RobotModel, n_frames: int = 60, gamma: float = 0.5) -> SyntheticEpisode:
    """A synthetic reach-and-grasp episode of ``n_frames`` for ``robot`` (see the module docstring).

    Raises:
        InvalidViewInputError: ``n_frames`` < 2 or ``gamma`` outside [0, 1].

    """
    if isinstance(n_frames, bool) or not isinstance(n_frames, int) or n_frames < 2:
        raise InvalidViewInputError("n_frames", n_frames, "an integer >= 2")
    if not 0.0 <= gamma <= 1.0:
        raise InvalidViewInputError("gamma", gamma, "a control ratio in [0, 1] (0 = human alone)")
    human = load_robot("human_hand")
    kp_frames = sorted(human.config.keypoints, key=lambda f: human.config.keypoints[f])
    h_open, h_grasp = human.neutral(), np.clip(np.where(human.upper > 1.0, 0.8 * human.upper, 0.0), human.lower,
                                               human.upper)  # fmt: skip
    r_open, r_grasp = robot.neutral(), _grasp_q(robot)
    s = np.linspace(0.0, 1.0, n_frames)
    phase_human = _smoothstep((s - 0.35) / 0.6)
    phase_expert = _smoothstep((s - 0.2) / 0.5)
    reach = _smoothstep(s / 0.7)
    ext = 0.08 * robot.config.scaling  # reach distance [m] along +x (the palm normal of a hand at the identity)
    # A cylinder lying across the palm (axis along y), where the fingers close at the end of the reach.
    T_world_cyl = np.array(
        [[1.0, 0, 0, ext + 0.045], [0, 0, -1, 0], [0, 1, 0, 0.06 * robot.config.scaling], [0, 0, 0, 1]]
    )
    cylinder = SceneObject("demo_cylinder", "cylinder", (0.028, 0.16), T_world_cyl, opacity=0.75)
    frames = []
    for i in range(n_frames):
        q_h = r_open + phase_human[i] * (r_grasp - r_open)
        q_e = r_open + phase_expert[i] * (r_grasp - r_open)
        q_s = (1.0 - gamma) * q_h + gamma * q_e
        p_h = np.array([ext * reach[i], 0.025 * np.sin(2.0 * np.pi * 1.5 * s[i]) * (1 - reach[i] ** 4), 0.0])
        p_e = np.array([ext * _smoothstep(np.array(s[i] / 0.5)).item(), 0.0, 0.0])
        T_h, T_s = np.eye(4), np.eye(4)
        T_h[:3, 3] = p_h
        T_s[:3, 3] = (1.0 - gamma) * p_h + gamma * p_e
        hq = h_open + phase_human[i] * (h_grasp - h_open)
        keypoints = human.frame_positions(hq, kp_frames)
        frames.append(ViewFrame(q_h, q_s, keypoints, T_h, T_s, (cylinder,)))
    description = (
        f"synthetic reach-and-grasp of {robot.name} ({n_frames} frames, γ = {gamma:g}): white follows the human "
        "hand model's open-to-grasp phase in joint space, cyan mixes it with a scripted expert; not a recorded "
        "shared-control episode"
    )
    return SyntheticEpisode(frames=tuple(frames), gamma=gamma, description=description)
