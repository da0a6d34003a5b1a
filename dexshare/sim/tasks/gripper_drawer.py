"""``gripper_drawer``: the Panda gripper grasps a drawer's handle and pulls the drawer open."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Decision, ReactiveExpert, Scene, rot_error
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import rot_y, rot_z
from dexshare.sim.tasks._common import PANDA_OPEN, PANDA_TCP

OPEN_THRESHOLD = 0.12  # drawer opening [m] that counts as open


class GripperDrawer(MujocoTask):
    """Grasp the vertical bar handle and pull the drawer open.

    Initial state: cabinet at x in [0.12, 0.2], y in [-0.12, 0.12] [m], yaw in [-15, 15] deg, drawer closed;
    gripper open, pointing along the cabinet's +x (towards the front), 0.15-0.25 m in front of the handle.
    The drawer is a slide joint (range 0-0.18 m) with damping 3 N s/m and dry friction 1 N.
    Success: the drawer's slide joint is open more than 0.12 m.
    Task obs: handle position (3), drawer opening (1), cabinet yaw (1).
    """

    task_name = "gripper_drawer"
    robot_name = "panda_gripper"
    description = "grasp a drawer handle and pull the drawer open past 12 cm"
    scene = "tasks/gripper_drawer.xml"
    default_horizon = 150
    workspace = ((-0.5, -0.4, 0.04), (0.4, 0.4, 0.5))
    task_obs_layout = (("handle_pos", 3), ("drawer_opening", 1), ("cabinet_yaw", 1))
    relative_points = ("handle_pos",)

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        yaw = rng.uniform(-0.26, 0.26)
        self._yaw = yaw
        cab = self.model.body("cabinet")
        cab.pos[:] = [rng.uniform(0.12, 0.2), rng.uniform(-0.12, 0.12), 0.0]
        cab.quat[:] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        import mujoco

        mujoco.mj_kinematics(self.model, self.data)
        handle = self.data.site("handle").xpos.copy()
        R = self._approach_R(yaw + rng.uniform(-0.2, 0.2))
        back = rng.uniform(0.15, 0.25) + PANDA_TCP
        p = handle - R[:, 2] * back + np.array([0.0, rng.uniform(-0.05, 0.05), rng.uniform(0.03, 0.1)])
        return p, R, np.array([PANDA_OPEN])

    @staticmethod
    def _approach_R(yaw: float) -> np.ndarray:
        """Gripper pointing along heading ``yaw`` (+z_hand horizontal), fingers closing horizontally."""
        return rot_z(yaw) @ rot_y(np.pi / 2)

    def _task_obs(self) -> np.ndarray:
        return np.concatenate([self.data.site("handle").xpos, self.data.joint("drawer").qpos, [self._yaw]])

    def _task_state(self) -> dict[str, Any]:
        return {
            "handle_pos": self.data.site("handle").xpos.copy(),
            "opening": float(self.data.joint("drawer").qpos[0]),
            "cabinet_R": self.data.body("cabinet").xmat.reshape(3, 3).copy(),
        }

    def _task_success(self) -> bool:
        return bool(self.data.joint("drawer").qpos[0] > OPEN_THRESHOLD)

    def make_expert(self) -> Expert:
        """A :class:`DrawerExpert` for this task's observation."""
        return DrawerExpert(self.spec, self.object_space, ("handle_pos",))


class DrawerExpert(ReactiveExpert):
    """Approach the handle along the drawer axis, close on the bar, pull straight back; from ``obs`` alone.

    The drawer axis comes from the observed cabinet yaw. The handle is *grasped* when the gripper width is that of
    a grasp on the bar (0.8-3 cm) and the bar is within 1.5 cm of the tool centre point. Rules, first match:

    - grasped: pull the bar 4 cm further out each step (slowly) until the drawer is 16.5 cm open, then hold
      (``pull``, ``hold``);
    - the tool centre point at the bar (1 cm, 0.1 rad), or already closing around it (width < 5 cm, 1.5 cm):
      close (``close``);
    - in line in front of the bar (1 cm off the axis): advance with the fingers open (width > 5 cm), opening them
      first in place (``advance``, ``open``);
    - else: open and go to 8 cm in front of the bar on its axis (``pre_grasp``).
    """

    def decide(self, s: Scene) -> Decision:
        """The rules above, applied to the scene ``s``."""
        h = s["handle_pos"]
        psi = s.scalar("cabinet_yaw")
        u = np.array([np.cos(psi), np.sin(psi), 0.0])  # into the cabinet
        R = GripperDrawer._approach_R(psi)
        tcp = s.p + s.R[:, 2] * PANDA_TCP
        width = float(s.fingers[0])
        rel = h - tcp
        along = float(rel @ u)
        lateral = float(np.linalg.norm(rel - along * u))
        opened, closed = np.array([PANDA_OPEN]), np.array([0.0])

        def wrist_at(tcp_goal: np.ndarray) -> np.ndarray:
            return tcp_goal - u * PANDA_TCP

        grasp = h + u * 0.004
        if 0.008 < width < 0.03 and float(np.linalg.norm(rel)) < 0.015:
            if s.scalar("drawer_opening") < 0.165:
                return Decision("pull", wrist_at(h - u * 0.04), R, closed, speed=0.4)
            return Decision("hold", wrist_at(grasp), R, closed)
        yaw_ok = rot_error(R, s.R) < 0.1
        closing = width < 0.05 and float(np.linalg.norm(grasp - tcp)) < 0.015
        if (float(np.linalg.norm(grasp - tcp)) < 0.01 and yaw_ok) or closing:
            return Decision("close", wrist_at(grasp), R, closed)
        if lateral < 0.01 and along > 0.0 and yaw_ok:
            if width < 0.05:
                return Decision("open", s.p, R, opened)
            return Decision("advance", wrist_at(grasp), R, opened)
        return Decision("pre_grasp", wrist_at(h - u * 0.08), R, opened)
