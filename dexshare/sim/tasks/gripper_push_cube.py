"""``gripper_push_cube``: the Panda gripper pushes a cube across a line into a target disc."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Decision, ReactiveExpert, Scene, nearest_yaw, rot_error
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.tasks._common import PANDA_TCP, gripper_down, yaw_of

CUBE_HALF = 0.025
TARGET_RADIUS = 0.05
PUSH_WIDTH = 0.03  # gripper width while pushing: two finger pads side by side [m]
PUSH_TCP_Z = 0.02  # fingertip height while pushing: below the cube's centre of mass [m]
HOVER_TCP_Z = 0.09  # fingertip height while moving over the table [m]


class GripperPushCube(MujocoTask):
    """Push the cube across the line x = 0 into the target disc (the cube cannot be lifted by pushing).

    Initial state: cube at x in [-0.18, -0.1], y in [-0.12, 0.12] [m], yaw in [-45, 45] deg; target disc centre
    (radius 0.05 m) at x in [0.1, 0.18], y in [-0.12, 0.12]; gripper pointing down, 0.12-0.2 m above the table.
    Success: the cube's centre is beyond the line (x > 0), within 0.05 m of the target centre, on the table.
    Task obs: cube position (3), cube quaternion (4), target position (2).
    """

    task_name = "gripper_push_cube"
    robot_name = "panda_gripper"
    description = "push a cube across a line into a target region"
    scene = "tasks/gripper_push_cube.xml"
    default_horizon = 200
    workspace = ((-0.4, -0.4, 0.03 + PANDA_TCP - 0.02), (0.4, 0.4, 0.5))
    task_obs_layout = (("cube_pos", 3), ("cube_quat", 4), ("target_xy", 2))
    relative_points = ("cube_pos",)

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cube = np.array([rng.uniform(-0.18, -0.1), rng.uniform(-0.12, 0.12), CUBE_HALF + 1e-4])
        yaw = rng.uniform(-np.pi / 4, np.pi / 4)
        c, s = np.cos(yaw), np.sin(yaw)
        self.set_free_pose("cube", cube, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("target").pos[:] = [rng.uniform(0.1, 0.18), rng.uniform(-0.12, 0.12), 0.0]
        p = np.array([rng.uniform(-0.25, -0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.12, 0.2) + PANDA_TCP])
        return p, gripper_down(rng.uniform(-0.3, 0.3)), np.array([PUSH_WIDTH])

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("cube")
        return np.concatenate([j.qpos[:3], j.qpos[3:7], self.model.body("target").pos[:2]])

    def _task_state(self) -> dict[str, Any]:
        return {"cube_pos": self.data.body("cube").xpos.copy(), "target_pos": self.model.body("target").pos.copy()}

    def _task_success(self) -> bool:
        cube = self.data.body("cube").xpos
        d = float(np.linalg.norm(cube[:2] - self.model.body("target").pos[:2]))
        return bool(cube[0] > 0.0 and d < TARGET_RADIUS and cube[2] < CUBE_HALF + 0.01)

    def make_expert(self) -> Expert:
        """A :class:`PushExpert` for this task's observation."""
        return PushExpert(self.spec, self.object_space, ("cube_pos",))


class PushExpert(ReactiveExpert):
    """Stand behind the cube on the cube-target line, lower the finger pads, push; from ``obs`` alone.

    Each step the push direction is the observed cube-to-target direction. The fingertips are *low* when they
    are within 2.5 cm of the pushing height (2 cm); *behind* the cube when they are on the far side of it from
    the target, at most 6 cm off its face. Rules, first match:

    - low: behind the cube, within 3 cm of the line and 0.25 rad of its heading, push through the cube towards
      the target (slowly, re-aimed each step) (``push``); else rise (``lift``);
    - over the standing point (1 cm, 0.1 rad), 4 cm behind the cube on the line: descend (``descend``);
    - below the cube's top + 2 cm elsewhere: rise straight up (``lift``); else go over the standing point
      (``approach``).
    """

    def decide(self, s: Scene) -> Decision:
        """The rules above, applied to the scene ``s``."""
        cube, target = s["cube_pos"], s["target_xy"]
        d = target - cube[:2]
        d = d / max(float(np.linalg.norm(d)), 1e-9)
        R = gripper_down(nearest_yaw(float(np.arctan2(d[1], d[0])), yaw_of(s.R), np.pi))
        tcp = s.p + s.R[:, 2] * PANDA_TCP
        rel = tcp[:2] - cube[:2]
        along = float(d @ rel)
        lateral = abs(float(d[0] * rel[1] - d[1] * rel[0]))
        yaw_err = rot_error(R, s.R)
        standoff = CUBE_HALF + 0.012
        fingers = np.array([PUSH_WIDTH])

        def wrist(xy: np.ndarray, tcp_z: float) -> np.ndarray:
            return np.array([xy[0], xy[1], tcp_z + PANDA_TCP])

        if tcp[2] < PUSH_TCP_Z + 0.025:
            if -(standoff + 0.06) < along < -CUBE_HALF and lateral < 0.03 and yaw_err < 0.25:
                return Decision("push", wrist(cube[:2] - d * (standoff - 0.03), PUSH_TCP_Z), R, fingers, speed=0.35)
            return Decision("lift", wrist(s.p[:2], HOVER_TCP_Z), R, fingers)
        stand = cube[:2] - d * (standoff + 0.04)
        if float(np.linalg.norm(tcp[:2] - stand)) < 0.01 and yaw_err < 0.1:
            return Decision("descend", wrist(stand, PUSH_TCP_Z), R, fingers)
        if tcp[2] < 2 * CUBE_HALF + 0.02:
            return Decision("lift", wrist(s.p[:2], HOVER_TCP_Z), R, fingers)
        return Decision("approach", wrist(stand, HOVER_TCP_Z), R, fingers)
