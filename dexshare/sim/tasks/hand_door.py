"""``hand_door``: the Allegro hand turns a door's lever handle to release its latch, then pulls the door open."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim._phase_legacy import Phase, PhaseExpert, const, fixed
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import so3_exp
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
        """Hook the fingers over the lever, rotate the wrist about the handle axis, then about the door hinge."""

        def plan(info: dict[str, Any]) -> list[Phase]:
            st = info["state"]
            Rf = st["frame_R"]
            R0 = hand_palm_down(yaw_of(Rf))
            p0 = st["lever_pos"] - FINGER_REACH * R0[:, 2] + np.array([0.0, 0.0, PALM_ABOVE])
            handle_axis, hinge_axis = -Rf[:, 0], -Rf[:, 2]
            hub, hinge = st["hub_pos"], st["hinge_pos"]

            def pose(theta: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
                A, B = so3_exp(theta * handle_axis), so3_exp(phi * hinge_axis)
                p = hub + A @ (p0 - hub)
                return hinge + B @ (p - hinge), B @ A @ R0

            opened, hooked = const(HOOK_OPEN), const(HOOK_CLOSED)
            phases = [
                Phase("approach", fixed(p0 + np.array([0.0, 0.0, 0.08]), R0), opened, tol=0.01),
                Phase("descend", fixed(p0, R0), opened, tol=0.003),
                Phase("hook", fixed(p0, R0), hooked, min_steps=12),
            ]
            for k, theta in enumerate((0.35, 0.7, 0.8)):
                phases.append(Phase(f"turn_{k}", fixed(*pose(theta, 0.0)), hooked, tol=0.004, max_steps=30))
            for k, phi in enumerate(np.linspace(0.1, 0.7, 7)):
                goal = fixed(*pose(0.8, float(phi)))
                phases.append(Phase(f"pull_{k}", goal, hooked, tol=0.006, speed=0.5, max_steps=40))
            return phases

        return PhaseExpert(plan, self.config.max_dp, self.config.max_dr)
