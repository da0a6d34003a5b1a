"""``hand_hammer``: the Allegro hand picks up a hammer and strikes a nail until it is driven into a board."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Decision, ReactiveExpert, Scene, closure, nearest_yaw, rot_error, yaw_only
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import quat_to_mat
from dexshare.sim.tasks._common import body_yaw, finger_yaw, hand_palm_down
from dexshare.sim.tasks.hand_grasp import HAND_CLOSED, HAND_OPEN, PALM_DEPTH, PALM_REACH

DRIVEN = -0.025  # nail joint position [m] that counts as driven in
HANDLE_TOP = 0.06  # height of the handle's top when the hammer lies on the table [m]
GRIPPED = 0.55  # finger closure of a power grasp wrapped around the handle
HANDLE_HALF = 0.015  # half the handle's thickness [m]
HAMMER_REST_Z = HANDLE_TOP - HANDLE_HALF  # the hammer's origin (handle centre) lying on the table [m]
HOVER = 0.2


class HandHammer(MujocoTask):
    """Pick up the hammer by its handle and strike the nail until it is 2.5 cm deep.

    The nail sits on a slide joint (range 0 to -3.5 cm) with 6 N of dry friction and 30 N s/m of damping; it
    moves only when the hammer's head pushes it. Initial state: hammer at x in [-0.1, 0.05], y in [-0.2, -0.12]
    [m], yaw in [-20, 20] deg (head towards +y); board at x in [-0.05, 0.08], y in [0.06, 0.14]; hand open,
    palm down, 0.2-0.25 m above the table.
    Success: the nail's slide joint is below -0.025 m.
    Task obs: hammer position (3), hammer quaternion (4), hammer face position (3), nail top position (3),
    nail depth (1).
    """

    task_name = "hand_hammer"
    robot_name = "allegro_right"
    description = "pick up a hammer and strike a nail until it is driven into a board"
    scene = "tasks/hand_hammer.xml"
    default_horizon = 250
    workspace = ((-0.4, -0.4, 0.03), (0.4, 0.4, 0.5))
    task_obs_layout = (("hammer_pos", 3), ("hammer_quat", 4), ("face_pos", 3), ("nail_top", 3), ("nail_depth", 1))
    relative_points = ("hammer_pos", "face_pos", "nail_top")

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        yaw = rng.uniform(-0.35, 0.35)
        c, s = np.cos(yaw), np.sin(yaw)
        pos = np.array([rng.uniform(-0.1, 0.05), rng.uniform(-0.2, -0.12), 0.045 + 1e-4])
        self.set_free_pose("hammer", pos, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("board").pos[:] = [rng.uniform(-0.05, 0.08), rng.uniform(0.06, 0.14), 0.0]
        p = np.array([rng.uniform(-0.15, 0.0), rng.uniform(-0.1, 0.1), rng.uniform(0.2, 0.25)])
        return p, hand_palm_down(rng.uniform(-0.3, 0.3)), HAND_OPEN.copy()

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("hammer")
        return np.concatenate(
            [j.qpos[:3], j.qpos[3:7], self.site_pos("hammer_face"), self.site_pos("nail_top"),
             self.data.joint("nail").qpos]
        )  # fmt: skip

    def _task_state(self) -> dict[str, Any]:
        p, R = self.body_pose("hammer")
        return {
            "hammer_pos": p,
            "hammer_R": R,
            "face_pos": self.site_pos("hammer_face"),
            "nail_top": self.site_pos("nail_top"),
            "nail_depth": float(self.data.joint("nail").qpos[0]),
        }

    def _task_success(self) -> bool:
        return bool(self.data.joint("nail").qpos[0] < DRIVEN)

    def make_expert(self) -> Expert:
        """A :class:`HammerExpert` for this task's observation."""
        return HammerExpert(self.spec, self.object_space, ("hammer_pos", "face_pos", "nail_top"))


class HammerExpert(ReactiveExpert):
    """Power grasp on the handle, lift, bring the head's face over the nail, drive it down; from ``obs`` alone.

    The grasp signal is the finger closure ``c`` (as in :class:`~dexshare.sim.tasks.hand_pick_place.
    HandPickPlaceExpert`). The hammer is *lifted in the hand* when it is off the table (its centre 8 mm above
    rest), ``c > 0.4`` and the handle is within 10 cm of the grasp centre under the palm; *gripped* on the table
    when ``c > 0.55`` (the fingers have wrapped under the handle) and the handle is within 10 cm of it. Rules,
    first match:

    - lifted (the palm kept level at its current heading): the face within 2 cm (xy) of the nail and less than
      8 cm above it: drive the face 4 cm below the nail's top, at full speed (``strike``; pressing on until the
      nail is in); the face elsewhere and low (less than 2 cm over the nail top): rise (``lift``); else carry
      the face over the nail, 5 cm above it (``align``);
    - gripped: start lifting, slowly (``lift``);
    - the palm at the grasp pose over the handle (1.2 cm, heading within 0.1 rad) and not closed on nothing, or
      the fingers already closing around the handle (``0.2 < c < 0.9``, 3 cm): close (``close``);
    - else open and go to the grasp pose down a funnel (as the pick-and-place expert) (``descend``,
      ``approach``).
    """

    def decide(self, s: Scene) -> Decision:
        """The rules above, applied to the scene ``s``."""
        hammer, face, nail = s["hammer_pos"], s["face_pos"], s["nail_top"]
        c = closure(s.fingers, HAND_OPEN, HAND_CLOSED)
        R = hand_palm_down(nearest_yaw(body_yaw(quat_to_mat(s["hammer_quat"])), finger_yaw(s.R), np.pi))
        f = R[:, 2]
        opened, closed = HAND_OPEN, HAND_CLOSED
        centre = s.p + PALM_REACH * s.R[:, 2] + (PALM_DEPTH + HANDLE_HALF) * s.R[:, 0]
        near = float(np.linalg.norm(hammer - centre))
        if hammer[2] > HAMMER_REST_Z + 0.008 and c > 0.4 and near < 0.1:
            R = hand_palm_down(finger_yaw(s.R))  # in the hand the object turns with it: keep the heading
            off = nail[:2] - face[:2]
            if float(np.linalg.norm(off)) < 0.02 and face[2] < nail[2] + 0.08:
                goal = s.p + np.array([off[0], off[1], (nail[2] - 0.04) - face[2]])
                return Decision("strike", goal, R, closed, speed=1.0)
            if face[2] < nail[2] + 0.02:
                return Decision("lift", s.p + np.array([0.0, 0.0, nail[2] + 0.05 - face[2]]), R, closed)
            goal = s.p + np.array([off[0], off[1], nail[2] + 0.05 - face[2]])
            return Decision("align", goal, R, closed)
        soft = yaw_only(R, s.R, 2)
        if c > GRIPPED and near < 0.1:
            return Decision("lift", np.array([*s.p[:2], HOVER]), R, closed, speed=0.25)
        grasp_z = hammer[2] + HANDLE_HALF + PALM_DEPTH
        grasp = np.array([*(hammer[:2] - PALM_REACH * f[:2]), grasp_z])
        off = float(np.linalg.norm(grasp[:2] - s.p[:2]))
        at_grasp = off < 0.012 and s.p[2] < grasp_z + 0.012 and rot_error(soft, s.R) < 0.1 and c < 0.9
        if at_grasp or (0.2 < c < 0.9 and near < 0.03):
            return Decision("close", np.array([*grasp[:2], max(float(s.p[2]), grasp_z)]), R, closed)
        if off > 0.02 and s.p[2] < grasp_z + 0.02:
            return Decision("approach", np.array([*s.p[:2], grasp_z + 0.05]), R, opened)
        up = float(np.clip(4.0 * (off - 0.006), 0.0, 0.05))
        if c > 0.25:
            up = max(up, 0.02)
        low = s.p[2] < grasp_z + 0.04
        phase = "descend" if off < 0.012 else "approach"
        return Decision(phase, grasp + np.array([0.0, 0.0, up]), soft if low else R, opened)
