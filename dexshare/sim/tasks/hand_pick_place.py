"""``hand_pick_place``: the Allegro hand grasps a block with a power grasp and places it into a container."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Decision, ReactiveExpert, Scene, closure, nearest_yaw, rot_error, yaw_only
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import quat_to_mat
from dexshare.sim.tasks._common import body_yaw, finger_yaw, hand_palm_down
from dexshare.sim.tasks.hand_grasp import HAND_CLOSED, HAND_OPEN, PALM_DEPTH, PALM_REACH

BLOCK_HALF = np.array([0.03, 0.05, 0.035])
CONTAINER_INNER = (0.11, 0.09)  # half x, half y of the container's inside [m]
FLOOR_Z = 0.008  # the container floor's top [m]
#: Wrist (palm_link) heights [m]: grasping, approaching, carrying.
GRASP_Z = 2 * BLOCK_HALF[2] + PALM_DEPTH
CLEAR_Z = GRASP_Z + 0.05
CARRY_Z = 0.2
OPENED = 0.25  # finger closure below which the hand counts as open
GRIPPED = 0.53  # finger closure of a power grasp that has closed on the block


class HandPickPlace(MujocoTask):
    """Grasp the block (palm down, fingers and thumb around it) and place it into the container.

    Initial state: block at x in [-0.08, 0.08], y in [-0.2, -0.08] [m], yaw in [-30, 30] deg; container centre
    at x in [-0.08, 0.08], y in [0.14, 0.2]; hand open, palm down, 0.2-0.25 m above the table.
    Success: the block's centre is inside the container (|dx| < 0.11, |dy| < 0.09 m, z < 0.06 m), the block is
    still (speed < 0.05 m/s) and the hand does not touch it.
    Task obs: block position (3), block quaternion (4), container position (3).
    """

    task_name = "hand_pick_place"
    robot_name = "allegro_right"
    description = "grasp a block with the dexterous hand and place it into a container"
    scene = "tasks/hand_pick_place.xml"
    default_horizon = 200
    workspace = ((-0.4, -0.4, 0.03), (0.4, 0.4, 0.5))
    task_obs_layout = (("block_pos", 3), ("block_quat", 4), ("container_pos", 3))
    relative_points = ("block_pos", "container_pos")

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.2, -0.08), BLOCK_HALF[2] + 1e-4])
        yaw = rng.uniform(-np.pi / 6, np.pi / 6)
        c, s = np.cos(yaw), np.sin(yaw)
        self.set_free_pose("block", pos, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("container").pos[:] = [rng.uniform(-0.08, 0.08), rng.uniform(0.14, 0.2), 0.0]
        p = np.array([rng.uniform(-0.15, 0.0), rng.uniform(-0.1, 0.1), rng.uniform(0.2, 0.25)])
        return p, hand_palm_down(rng.uniform(-0.3, 0.3)), HAND_OPEN.copy()

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("block")
        return np.concatenate([j.qpos[:3], j.qpos[3:7], self.data.body("container").xpos])

    def _task_state(self) -> dict[str, Any]:
        p, R = self.body_pose("block")
        return {"block_pos": p, "block_R": R, "container_pos": self.data.body("container").xpos.copy()}

    def _task_success(self) -> bool:
        pos = self.data.body("block").xpos
        rel = pos - self.data.body("container").xpos
        still = float(np.linalg.norm(self.data.joint("block").qvel[:3])) < 0.05
        inside = abs(rel[0]) < CONTAINER_INNER[0] and abs(rel[1]) < CONTAINER_INNER[1] and pos[2] < 0.06
        return bool(inside and still and not self.robot_contacts({"block"}))

    def make_expert(self) -> Expert:
        """A :class:`HandPickPlaceExpert` for this task's observation."""
        return HandPickPlaceExpert(self.spec, self.object_space, ("block_pos", "container_pos"))


class HandPickPlaceExpert(ReactiveExpert):
    """Palm-down power grasp, lift, carry over the container, lower, release, withdraw; from ``obs`` alone.

    The grasp signal is the finger closure ``c`` (the observed joints projected on open -> power grasp, 0 open,
    1 closed on nothing). The block is *lifted in the hand* when it is off the table (its centre 8 mm above
    rest), within 10 cm of the grasp centre under the palm and ``c > 0.4``; it is *gripped* on the table when
    ``c > 0.53`` (the fingers have closed on it) and it is within 8 cm of the grasp centre. Rules, first match:

    - in the container (inside the walls, centre below 6 cm): open while rising very slowly, faster once the
      fingers are opening (closure < 0.6) (``release``, ``retreat``);
    - lifted (the palm kept level at its current heading): rise to the carry height, bring the block over the
      container (2 cm), lower it to 1 cm over the floor (``lift``, ``carry``, ``lower``);
    - gripped: start lifting, slowly (``lift``);
    - the palm at the grasp pose (1.2 cm, heading within 0.1 rad) and not closed on nothing, or already
      closing around it (``0.2 < c < 0.9``, block within 3 cm of the grasp centre): close (``close``);
    - else open and go to the grasp pose down a funnel: the goal height over it shrinks with the horizontal
      offset and stays 2 cm up until the hand is open (``descend`` within 1.2 cm, ``approach``); more than
      1 cm under the clearance height and more than 2 cm off, rise first.

    Low over the block and in contact the wrist's heading is corrected but not its tilt (:func:`yaw_only`).
    """

    def decide(self, s: Scene) -> Decision:
        """The rules above, applied to the scene ``s``."""
        block, box = s["block_pos"], s["container_pos"]
        c = closure(s.fingers, HAND_OPEN, HAND_CLOSED)
        R = hand_palm_down(nearest_yaw(body_yaw(quat_to_mat(s["block_quat"])), finger_yaw(s.R), np.pi))
        f = R[:, 2]
        opened, closed = HAND_OPEN, HAND_CLOSED
        centre = s.p + PALM_REACH * s.R[:, 2] + (PALM_DEPTH + BLOCK_HALF[2]) * s.R[:, 0]
        off_box = block[:2] - box[:2]
        if abs(off_box[0]) < CONTAINER_INNER[0] and abs(off_box[1]) < CONTAINER_INNER[1] and block[2] < 0.06:
            up = np.array([*s.p[:2], CARRY_Z])
            if c > 0.6:  # rising slowly frees fingers pinned between the block and the floor
                return Decision("release", up, R, opened, speed=0.15)
            return Decision("retreat", up, R, opened, speed=0.4)
        lifted = block[2] > BLOCK_HALF[2] + 0.008 and c > 0.4 and float(np.linalg.norm(block - centre)) < 0.1
        if lifted:
            R = hand_palm_down(finger_yaw(s.R))  # in the hand the object turns with it: keep the heading
            if float(np.linalg.norm(off_box)) > 0.02:
                if s.p[2] < CARRY_Z - 0.02:
                    return Decision("lift", np.array([*s.p[:2], CARRY_Z]), R, closed)
                return Decision("carry", np.array([*(s.p[:2] - off_box), CARRY_Z]), R, closed)
            drop = s.p[2] - (block[2] - (FLOOR_Z + BLOCK_HALF[2] + 0.01))
            return Decision("lower", np.array([*(s.p[:2] - off_box), drop]), R, closed)
        soft = yaw_only(R, s.R, 2)
        if c > GRIPPED and float(np.linalg.norm(block - centre)) < 0.08:
            return Decision("lift", np.array([*s.p[:2], CARRY_Z]), soft, closed, speed=0.25)
        grasp = np.array([*(block[:2] - PALM_REACH * f[:2]), GRASP_Z])
        off = float(np.linalg.norm(grasp[:2] - s.p[:2]))
        yaw_err = rot_error(soft, s.R)
        closing = 0.2 < c < 0.9 and float(np.linalg.norm(block - centre)) < 0.03
        if (off < 0.012 and s.p[2] < GRASP_Z + 0.012 and yaw_err < 0.1 and c < 0.9) or closing:
            return Decision("close", grasp + np.array([0.0, 0.0, 0.002]), soft, closed)
        if off > 0.02 and s.p[2] < CLEAR_Z - 0.01:
            return Decision("approach", np.array([*s.p[:2], CLEAR_Z]), R, opened)
        low = s.p[2] < GRASP_Z + 0.04
        return Decision("descend" if off < 0.012 else "approach", funnel(grasp, off, c), soft if low else R, opened)


def funnel(grasp: np.ndarray, off: float, closure: float) -> np.ndarray:
    """Goal over ``grasp``: lower as the horizontal offset ``off`` [m] shrinks, held 2 cm up until the hand is open."""
    up = float(np.clip(4.0 * (off - 0.006), 0.0, CLEAR_Z - GRASP_Z))
    if closure > OPENED:
        up = max(up, 0.02)
    return np.array([grasp[0], grasp[1], grasp[2] + up])
