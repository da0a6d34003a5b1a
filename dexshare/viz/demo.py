"""The episodes behind ``dexshare viz demo`` (both work on a fresh install, no recorded data).

:func:`shared_control_episode` (the default of ``viz demo``) is a *real* shared-control episode of a MuJoCo task:
a :class:`~dexshare.operators.human.SimulatedHuman` (the task's scripted expert performed by a simulated hand seen
through the camera noise measured on the real video) is the human, a diffusion agent trained on the spot on a few
expert demonstrations shares control through the diffusion blender, and the frames show the human's action (white,
with its keypoints) beside the executed one (cyan) with the task's objects.

:func:`synthetic_grasp_episode` (``viz demo --synthetic``) is *synthetic* and says so: the human hand model
(``human_hand`` URDF) closes from open to a power grasp while its wrist reaches for a cylinder with a small
side-to-side wobble; its 21 keypoints come from that model's forward kinematics. The robot's "human-only" joints
follow the same open-to-grasp phase in joint space (no retargeting solver is involved), and the "shared" hand is
the linear mix ``(1 - γ) human + γ expert`` with a scripted expert that reaches straight and closes earlier.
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


# ---------------------------------------------------------------------------------------------- a real episode
@dataclass(frozen=True)
class SharedControlEpisode:
    """The frames of :func:`shared_control_episode` and what they are.

    Attributes:
        frames: one :class:`ViewFrame` per control step.
        gamma: the requested control ratio.
        description: the page's caption (what the hands are, how the agent was trained, success).
        info: ``task``, ``seed``, ``success``, ``gamma_effective`` (mean k / K), ``agent`` (how it was trained) or
            ``agent_error`` (why none could be trained: the episode is then the human alone).

    """

    frames: tuple[ViewFrame, ...]
    gamma: float
    description: str
    info: dict[str, object]


def shared_control_episode(
    task_name: str = "hand_pick_place",
    n_frames: int = 60,
    gamma: float = 0.5,
    *,
    seed: int = 0,
    human: str = "simulated",
    demos: int = 3,
    train_steps: int = 400,
) -> SharedControlEpisode:
    """A real shared-control episode of ``task_name`` in MuJoCo, for the view.

    The human is a :class:`~dexshare.operators.human.SimulatedHuman` (``human="simulated"``: the task's scripted
    expert's intent performed by a simulated hand, seen through the calibrated camera noise and retargeted by the
    SDK; its keypoints are drawn) or the scripted expert itself (``human="expert"``: no hand, no skeleton); the agent
    is a :class:`~dexshare.agents.DiffusionAgent` trained on the spot on ``demos`` expert demonstrations for
    ``train_steps`` steps (:func:`dexshare.learn.quick_agent.train_quick_agent`); the executed action is the
    diffusion blend of a_h at ``gamma``. White: a_h's fingers at the wrist command a_h alone would give from the
    current one (the human closes its loop on the shared command); cyan: the simulated hand (commanded fingers,
    actual wrist) with the task's objects.
    If no agent can be trained (torch missing), the episode is the human alone and the caption says why.

    Raises:
        InvalidViewInputError: ``n_frames`` < 2, ``gamma`` outside [0, 1], or ``human`` not a valid choice.

    """
    if isinstance(n_frames, bool) or not isinstance(n_frames, int) or n_frames < 2:
        raise InvalidViewInputError("n_frames", n_frames, "an integer >= 2")
    if not 0.0 <= gamma <= 1.0:
        raise InvalidViewInputError("gamma", gamma, "a control ratio in [0, 1] (0 = human alone)")
    if human not in ("simulated", "expert"):
        raise InvalidViewInputError("human", human, "one of: expert, simulated")
    from dexshare.blend import IdentityBlender
    from dexshare.retarget.wrist import apply_delta
    from dexshare.sim import make
    from dexshare.viz.objects import task_objects

    task = make(task_name, horizon=n_frames)
    info: dict[str, object] = {"task": task.name, "seed": seed}
    blender: object
    try:
        from dexshare.blend import DiffusionBlender
        from dexshare.learn.quick_agent import train_quick_agent

        demo_task = make(task_name)  # the task's own horizon: the demonstrations run to the end
        quick = train_quick_agent(demo_task, episodes=demos, steps=train_steps, seed=seed)
        demo_task.close()
        blender = DiffusionBlender(quick.agent)
        info["agent"] = quick.describe()
    except ImportError as exc:  # torch (or the agents layer) missing: say so, show the human alone
        blender = IdentityBlender(task.action_size)
        info["agent_error"] = f"no agent could be trained ({exc}); the human alone (γ = 0) is shown"
    obs, tinfo = task.reset(1000 + seed)  # a seed none of the demonstrations used
    expert = task.make_expert()
    expert.reset()
    operator = None
    if human == "simulated":
        from dexshare.operators.human import SimulatedHuman

        operator = SimulatedHuman(task, skill="expert", noise="calibrated", seed=seed)
        operator.reset(1000 + seed)
    frames, ks, lost = [], [], 0
    for t in range(n_frames):
        keypoints = None
        if operator is not None:
            out = operator.act(obs, tinfo)
            a_h, keypoints = np.asarray(out.action, dtype=float), out.hand_keypoints
            lost += int(keypoints is None)
        else:
            a_h = np.asarray(expert.act(obs, tinfo), dtype=float)
        # The human closes its loop on the shared command, so the human-only wrist is where a_h takes the wrist
        # command from where it is (integrating a_h from the start would add up its corrections of the agent).
        T_human = apply_delta(np.asarray(tinfo["T_world_wrist_cmd"], dtype=float), a_h[:6])
        res = blender.blend(a_h, obs, gamma if "agent" in info else 0.0, rng=seed * 100_003 + t)
        ks.append(float(np.asarray(res.gamma).reshape(-1)[0]))
        obs, _r, terminated, truncated, tinfo = task.step(res.action)
        objects = task_objects(task).objects
        frames.append(ViewFrame(a_h[6:], np.asarray(tinfo["fingers_cmd"]), keypoints, T_human,
                                tinfo["T_world_wrist"], objects))  # fmt: skip
        if terminated or truncated:
            break
    who_human = (
        "a SimulatedHuman (the scripted expert's intent performed by a simulated hand through calibrated camera "
        f"noise; orange: its keypoints; {lost} frames without a hand)"
        if operator is not None
        else "the task's scripted expert (no camera hand)"
    )
    info.update(success=bool(tinfo["success"]), gamma_effective=round(float(np.mean(ks)), 4), frames=len(frames),
                human=human, frames_without_hand=lost)  # fmt: skip
    who = info.get("agent") or info["agent_error"]
    description = (
        f"{task.name}, a real MuJoCo episode ({len(frames)} steps at {task.spec.control_hz:g} Hz, γ = {gamma:g}): "
        f"white = the human's action, from {who_human}; cyan = the executed diffusion-blended action with the "
        f"objects; agent: {who}; success: {info['success']}"
    )
    task.close()
    return SharedControlEpisode(tuple(frames), gamma, description, info)


def episode_framing(
    robot: RobotModel, frames: tuple[ViewFrame, ...] | list[ViewFrame]
) -> tuple[float, np.ndarray, float]:
    """(column spacing [m], centre [m, world], camera distance [m]) for a page of a moving episode.

    The view's automatic framing looks at the first frame and spaces the columns by the hand's size; a task
    episode moves the hands across the scene (sideways too), so a page of it is framed on the hands' mean
    position (the centre: pass the frames through :func:`recentre`), with the columns spaced so that, wherever
    the hands are in the episode, the human-only hand stays in the left half of the default camera's image and
    the shared one in the right half, and the camera as close as keeps both columns and the motion in view
    (meshcat's 75 deg vertical field of view, a 16:9 page, 20 % margin).
    """
    from dexshare.viz.meshes import hand_extent, link_meshes

    extent = hand_extent(robot, link_meshes(robot))
    c_root = extent.mean(axis=0)
    T_root_wrist = robot.fk(robot.neutral(), [robot.config.wrist_frame])[robot.config.wrist_frame]
    c_wrist = np.linalg.inv(T_root_wrist) @ np.r_[c_root, 1.0]
    pts = []
    for f in frames:
        for T in (f.T_world_wrist, f.T_world_wrist if f.T_world_wrist_shared is None else f.T_world_wrist_shared):
            if T is not None:
                pts.append((np.asarray(T, dtype=float) @ c_wrist)[:3])
    if not pts:
        raise InvalidViewInputError("frames", frames, "at least one frame with a wrist pose")
    P = np.asarray(pts)
    target = P.mean(axis=0)
    half_hand = 0.5 * float(np.linalg.norm(extent[1] - extent[0]))
    dev_y = float(np.max(np.abs(P[:, 1] - target[1])))
    dev_z = float(np.max(np.abs(P[:, 2] - target[2])))
    spacing = 2.0 * (dev_y + half_hand)
    tan_v = np.tan(np.radians(37.5))  # half of the vertical field of view
    half_width, half_height = 0.5 * spacing + dev_y + half_hand, dev_z + half_hand
    distance = 1.2 * max(half_width / (tan_v * 16.0 / 9.0), half_height / tan_v) + float(np.ptp(P[:, 0])) / 2.0
    return spacing, target, distance


def recentre(frames: tuple[ViewFrame, ...] | list[ViewFrame], origin: np.ndarray) -> list[ViewFrame]:
    """The frames with every world pose (wrists, objects) moved by ``-origin`` [m].

    meshcat's default camera turns to look at the world origin, so a page of an episode that happens away from it
    (a task's hands 0.2 m above a table, off its centre) is drawn in coordinates centred on ``origin`` (the hands'
    mean position from :func:`episode_framing`); only positions change, nothing else.
    """
    shift = np.eye(4)
    shift[:3, 3] = -np.asarray(origin, dtype=float)

    def moved(T: object) -> object:
        return None if T is None else shift @ np.asarray(T, dtype=float)

    out = []
    for f in frames:
        objects = tuple(o.at(shift @ o.T_world_object) for o in f.objects)
        out.append(ViewFrame(f.q_human, f.q_shared, f.keypoints, moved(f.T_world_wrist), moved(f.T_world_wrist_shared),
                             objects))  # fmt: skip
    return out
