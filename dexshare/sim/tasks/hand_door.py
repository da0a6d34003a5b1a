"""``hand_door``: the Allegro hand turns a door's lever handle to release its latch, then pulls the door open."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.errors import SimError
from dexshare.sim.base import Expert, TaskSpec
from dexshare.sim.experts import Decision, ReactiveExpert, Scene, closure, rot_error, yaw_only
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import rot_y, rot_z, so3_exp
from dexshare.sim.tasks._common import hand_palm_down, yaw_of

OPEN_ANGLE = 0.4  # door angle [rad] that counts as open
#: Hook grasp on a lever: fingers reach over it and curl their distal links behind it; thumb tucked.
HOOK_OPEN = np.array([0.0, 0.0, 0.0, 0.0] * 3 + [0.3, 0.0, 0.0, 0.0])
HOOK_CLOSED = np.array([0.0, 0.5, 1.3, 1.1] * 3 + [0.3, 0.0, 0.0, 0.0])
FINGER_REACH = 0.093  # lever's distance along the fingers from palm_link in the hook grasp [m]
PALM_ABOVE = 0.025  # palm_link height above the lever's axis [m]


class HandDoor(MujocoTask):
    """Press the lever handle down to release the latch, then pull the door open past 0.4 rad.

    The latch is physical: the handle body carries a tongue that reaches past the door's free edge behind a
    fixed strike post, so the door cannot open until the lever is pressed down about 0.55 rad (a spring
    returns it up). Initial state: door frame at x in [0.12, 0.2], y in [-0.08, 0.08] [m], yaw in [-15, 15]
    deg, door closed, lever up; hand open, palm down, 0.25-0.3 m above the table in front of the door.
    Success: the door's hinge angle exceeds 0.4 rad.
    Task obs: lever position (3), handle angle (1), door angle (1), frame yaw (1).
    """

    task_name = "hand_door"
    robot_name = "allegro_right"
    description = "turn a door handle to release the latch, then pull the door open"
    scene = "tasks/hand_door.xml"
    default_horizon = 200
    workspace = ((-0.5, -0.5, 0.05), (0.4, 0.5, 0.5))
    task_obs_layout = (("lever_pos", 3), ("handle_angle", 1), ("door_angle", 1), ("frame_yaw", 1))
    relative_points = ("lever_pos",)

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        import mujoco

        yaw = rng.uniform(-0.26, 0.26)
        frame = self.model.body("frame")
        frame.pos[:] = [rng.uniform(0.12, 0.2), rng.uniform(-0.08, 0.08), 0.0]
        frame.quat[:] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_kinematics(self.model, self.data)
        lever = self.site_pos("lever_mid")
        p = lever + np.array([rng.uniform(-0.3, -0.2), rng.uniform(-0.08, 0.08), rng.uniform(0.1, 0.14)])
        return p, hand_palm_down(yaw + rng.uniform(-0.2, 0.2)), HOOK_OPEN.copy()

    def _task_obs(self) -> np.ndarray:
        R = self.data.body("frame").xmat.reshape(3, 3)
        return np.concatenate(
            [self.site_pos("lever_mid"), self.data.joint("handle").qpos, self.data.joint("door").qpos, [yaw_of(R)]]
        )

    def _task_state(self) -> dict[str, Any]:
        return {
            "lever_pos": self.site_pos("lever_mid"),
            "handle_angle": float(self.data.joint("handle").qpos[0]),
            "door_angle": float(self.data.joint("door").qpos[0]),
            "frame_R": self.data.body("frame").xmat.reshape(3, 3).copy(),
            "hub_pos": self.data.body("handle").xpos.copy(),
            "hinge_pos": self.data.body("door").xpos.copy(),
        }

    def _task_success(self) -> bool:
        return bool(self.data.joint("door").qpos[0] > OPEN_ANGLE)

    def make_expert(self) -> Expert:
        """A :class:`DoorExpert` for this task's observation (the door's geometry read from the model)."""
        import mujoco

        mujoco.mj_kinematics(self.model, self.data)
        door, handle = self.model.body("door"), self.model.body("handle")
        hub_in_door = np.array(handle.pos, dtype=float)  # the handle body sits unrotated in the door body
        lever_in_handle = np.array(self.model.site("lever_mid").pos, dtype=float)
        if np.any(np.abs(door.quat - [1, 0, 0, 0]) > 1e-9) or np.any(np.abs(handle.quat - [1, 0, 0, 0]) > 1e-9):
            raise SimError("hand_door: the door and handle bodies must be unrotated in their parents")
        return DoorExpert(self.spec, self.object_space, ("lever_pos",), hub_in_door, lever_in_handle)


class DoorExpert(ReactiveExpert):
    """Hook the fingers over the lever, press it down about its axis, then swing the door about its hinge.

    Decides from ``obs`` alone: the lever's position, the handle and door angles and the frame's yaw give the
    handle's pose, hence the *hook pose* (the wrist pose of a hook grasp on the lever in its current position,
    fixed in the handle's frame). The grasp signal is the hook closure ``c`` (the finger joints projected on
    open -> hook, 0 open, 1 curled on nothing). The lever is *hooked* when ``c > 0.4`` and the wrist is within
    3.5 cm of the hook pose. Rules, first match:

    - hooked, door still latched (angle < 0.12 rad) and handle above 0.75 rad to go: turn the hook pose 0.25 rad
      further down about the handle axis (``turn``); else swing it 0.2 rad further open about the hinge, the
      handle held down until the door is 0.25 rad open (``pull``);
    - (the hook pose of the lever up, where its spring holds it when nothing presses it) the wrist at the hook
      pose (1.2 cm, heading within 0.1 rad), fingers not curled on nothing, or the fingers
      already curling there (``0.2 < c < 0.9``, 2.5 cm): hook (``hook``);
    - else open the fingers and go to the hook pose down a funnel over it (lower as the horizontal offset
      shrinks; 2 cm up until the fingers are open, ``c < 0.25``), rising first if low and more than 2 cm off
      (``descend`` within 1.2 cm, ``approach``).

    Args:
        hub_in_door: (3,) the handle's pivot in the door's frame [m]; lever_in_handle: (3,) the lever's
            middle in the handle's frame [m].

    """

    def __init__(
        self,
        spec: TaskSpec,
        workspace: tuple[tuple[float, float, float], tuple[float, float, float]],
        points: tuple[str, ...],
        hub_in_door: np.ndarray,
        lever_in_handle: np.ndarray,
    ) -> None:
        super().__init__(spec, workspace, points)
        self.hub_in_door = np.asarray(hub_in_door, dtype=float)
        self.lever_in_handle = np.asarray(lever_in_handle, dtype=float)
        #: the hook grasp's wrist position in the handle's frame [m]
        self.wrist_in_handle = self.lever_in_handle + np.array([-FINGER_REACH, 0.0, PALM_ABOVE])

    def decide(self, s: Scene) -> Decision:
        """The rules above, applied to the scene ``s``."""
        psi, theta, phi = s.scalar("frame_yaw"), s.scalar("handle_angle"), s.scalar("door_angle")
        Rf = rot_z(psi)

        def handle_R(th: float, ph: float) -> np.ndarray:
            return so3_exp(ph * -Rf[:, 2]) @ so3_exp(th * -Rf[:, 0]) @ Rf

        hub = s["lever_pos"] - handle_R(theta, phi) @ self.lever_in_handle
        hinge = hub - so3_exp(phi * -Rf[:, 2]) @ Rf @ self.hub_in_door

        def hook(th: float, ph: float) -> tuple[np.ndarray, np.ndarray]:
            Rh = handle_R(th, ph)
            hub_now = hinge + so3_exp(ph * -Rf[:, 2]) @ Rf @ self.hub_in_door
            return hub_now + Rh @ self.wrist_in_handle, Rh @ rot_y(np.pi / 2)

        c = closure(s.fingers, HOOK_OPEN, HOOK_CLOSED)
        p_hook, R_hook = hook(theta, phi)
        dist = float(np.linalg.norm(s.p - p_hook))
        if c > 0.4 and dist < 0.035:
            if phi < 0.12 and theta < 0.75:
                return Decision("turn", *hook(min(theta + 0.25, 0.85), phi), HOOK_CLOSED)
            th = max(theta, 0.8) if phi < 0.25 else theta
            return Decision("pull", *hook(th, phi + 0.2), HOOK_CLOSED, speed=0.5)
        # Not hooked: go for the lever where its spring holds it (up), so that a hand pressing on it does not
        # chase it down.
        p_hook, R_hook = hook(0.0, phi)
        dist = float(np.linalg.norm(s.p - p_hook))
        off = float(np.linalg.norm(s.p[:2] - p_hook[:2]))
        soft = yaw_only(R_hook, s.R, 2)
        closing = 0.2 < c < 0.9 and dist < 0.025
        if (dist < 0.012 and rot_error(soft, s.R) < 0.1 and c < 0.9) or closing:
            return Decision("hook", p_hook, soft, HOOK_CLOSED)
        if off > 0.02 and s.p[2] < p_hook[2] + 0.02:
            return Decision("approach", np.array([*s.p[:2], p_hook[2] + 0.08]), R_hook, HOOK_OPEN)
        up = float(np.clip(4.0 * (off - 0.006), 0.0, 0.08))
        if c > 0.25:
            up = max(up, 0.02)
        goal = p_hook + np.array([0.0, 0.0, up])
        return Decision("descend" if off < 0.012 else "approach", goal, R_hook, HOOK_OPEN)
