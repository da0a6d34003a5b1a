"""Arm retargeter (``panda_arm``): wrist delta -> end-effector target -> arm IK, thumb-index aperture -> gripper.

Per frame, as in the method (``a = f_IK(P_t, P_t+1)``):

1. ``[dp, dr]`` = the change of the human wrist pose since the previous frame (:class:`WristDelta`, rotated into
   the robot's base frame by ``RetargetConfig.R_world_ref`` and scaled by ``translation_scale``);
2. the commanded end-effector pose (the robot's ``wrist_frame``, ``panda_hand``) moves by it:
   ``p' = p + dp``, ``R' = exp([dr]x) R`` (:func:`dexshare.geometry.apply_pose_delta`);
3. damped-least-squares IK (pinocchio frame Jacobian, ``LOCAL_WORLD_ALIGNED``) from the previous joints, the
   joint limits as hard bounds: each iterate is projected on the box and joints at a bound that the step pushes
   outwards are frozen for the rest of the solve, so the answer is always inside the limits;
4. the finger joint from the human thumb-index aperture, as the gripper retargeter does.

If the target cannot be reached (outside the workspace or against a limit: residual above ``reach_tol_m`` /
``reach_tol_rad``) the arm goes as close as it can, the result says ``info["ik_unreachable"] = True`` with the
residuals, and the commanded pose is re-anchored to the reached pose, so that the next motion starts from where
the arm is instead of from a pose it never reached. The action is ``[dp, dr, width]`` (7), the gripper's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import RetargetError
from dexshare.geometry import apply_pose_delta, pose_delta
from dexshare.hand.keypoints import HandKeypoints
from dexshare.retarget.base import RetargetConfig, Retargeter, RetargetResult
from dexshare.retarget.gripper import aperture_fraction

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

#: The Panda's usual "ready" configuration [rad], used as the arm's home when it is inside the limits.
PANDA_READY = (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398)


class ArmRetargeter(Retargeter):
    """Wrist delta -> end-effector pose -> DLS arm IK with hard joint limits (see the module docstring).

    Attributes:
        arm_idx: indices in ``q`` of the arm joints (those on the chain to the end-effector frame).
        finger_idx: indices in ``q`` of the other (gripper) joints, driven by the aperture.
        T_cmd: (4, 4) the commanded end-effector pose in the robot's root frame.

    """

    max_iters = 50
    damping = 1e-3
    reach_tol_m = 2e-3
    reach_tol_rad = 2e-2

    def __init__(self, robot: RobotModel, config: RetargetConfig) -> None:
        if robot.kind != "arm":
            raise RetargetError(f"robot {robot.name!r} is a {robot.kind}, not an arm; valid: a robot of kind arm")
        super().__init__(robot, config)
        import pinocchio as pin

        self._pin = pin
        model = robot.model
        self.ee_frame = robot.config.wrist_frame
        self._fid = robot._frame_ids[self.ee_frame]
        chain = set()
        jid = model.frames[self._fid].parentJoint
        while jid > 0:
            chain.add(str(model.names[jid]))
            jid = model.parents[jid]
        self.arm_idx = np.array([i for i, n in enumerate(robot.joint_names) if n in chain], dtype=int)
        self.finger_idx = np.array([i for i, n in enumerate(robot.joint_names) if n not in chain], dtype=int)
        if self.arm_idx.size == 0:
            raise RetargetError(f"robot {robot.name!r}: no joint of q moves its wrist frame {self.ee_frame!r}")
        self._v_idx = np.array([model.idx_vs[model.getJointId(robot.joint_names[i])] for i in self.arm_idx], dtype=int)
        tips = list(robot.config.fingertips.values())[:2]
        self._tips = tips if len(tips) == 2 and self.finger_idx.size else []
        self.home = self._home()
        self.T_cmd: np.ndarray = np.eye(4)
        if self._tips:
            lo, hi = self.home.copy(), self.home.copy()
            lo[self.finger_idx], hi[self.finger_idx] = robot.lower[self.finger_idx], robot.upper[self.finger_idx]
            self.min_width, self.max_width = self.width(lo), self.width(hi)
        self.reset()

    def _home(self) -> np.ndarray:
        q = self.robot.neutral()
        if self.robot.name == "panda_arm" or self.arm_idx.size == len(PANDA_READY):
            ready = np.asarray(PANDA_READY[: self.arm_idx.size])
            if np.all(ready >= self.robot.lower[self.arm_idx]) and np.all(ready <= self.robot.upper[self.arm_idx]):
                q[self.arm_idx] = ready
        if self.finger_idx.size:
            q[self.finger_idx] = self.robot.upper[self.finger_idx]  # gripper open
        return q

    # ------------------------------------------------------------------------------------------ kinematics
    def ee_pose(self, q: np.ndarray) -> np.ndarray:
        """``T_root_ee`` (4x4) of the end-effector frame at ``q``."""
        return self.robot.fk(q, [self.ee_frame])[self.ee_frame]

    def width(self, q: np.ndarray) -> float:
        """Distance [m] between the two fingertip frames at ``q`` (0 for an arm without a gripper)."""
        if not self._tips:
            return 0.0
        p = self.robot.frame_positions(q, self._tips)
        return float(np.linalg.norm(p[0] - p[1]))

    def _pose_error(self, q_full: np.ndarray, T_target: np.ndarray) -> np.ndarray:
        """The delta ``[dp, dr]`` (root frame) from the end-effector pose at ``q_full`` to ``T_target``."""
        self._pin.framesForwardKinematics(self.robot.model, self.robot.data, q_full)
        return pose_delta(self.robot.data.oMf[self._fid].homogeneous, T_target)

    def solve_ik(self, T_target: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """Joints (in limits) whose end-effector pose is closest to ``T_target``, starting from ``q0``."""
        pin, robot = self._pin, self.robot
        q = robot.check_q(q0).copy()
        lo, hi = robot.lower[self.arm_idx], robot.upper[self.arm_idx]
        free = np.ones(self.arm_idx.size, dtype=bool)
        e = self._pose_error(robot.full_q(q), T_target)
        it = 0
        for it in range(1, self.max_iters + 1):  # noqa: B007 - the count is reported
            if np.linalg.norm(e[:3]) < 1e-5 and np.linalg.norm(e[3:]) < 1e-4:
                break
            J = pin.computeFrameJacobian(
                robot.model, robot.data, robot.full_q(q), self._fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )[:, self._v_idx]
            Jf = J[:, free]
            dq = np.zeros(self.arm_idx.size)
            dq[free] = Jf.T @ np.linalg.solve(Jf @ Jf.T + self.damping * np.eye(6), e)
            step = np.max(np.abs(dq))
            if step > 0.3:
                dq *= 0.3 / step
            qa = q[self.arm_idx] + dq
            blocked = ((qa <= lo) & (dq < 0)) | ((qa >= hi) & (dq > 0))
            free &= ~blocked
            q[self.arm_idx] = np.clip(qa, lo, hi)
            e_new = self._pose_error(robot.full_q(q), T_target)
            if not free.any() or (np.linalg.norm(e_new) > np.linalg.norm(e) - 1e-12 and step < 1e-6):
                e = e_new
                break
            e = e_new
        return q, {
            "ik_iterations": it,
            "ik_position_error_m": float(np.linalg.norm(e[:3])),
            "ik_rotation_error_rad": float(np.linalg.norm(e[3:])),
            "joints_at_limit": [robot.joint_names[self.arm_idx[k]] for k in np.flatnonzero(~free)],
        }

    # ------------------------------------------------------------------------------------------ retarget
    def _retarget(self, kp: HandKeypoints) -> RetargetResult:
        delta, info = self.wrist.step(kp.T_ref_wrist)
        T_target = apply_pose_delta(self.T_cmd, delta)
        q, ik = self.solve_ik(T_target, self.q)
        info.update(ik, method="arm")
        unreachable = ik["ik_position_error_m"] > self.reach_tol_m or ik["ik_rotation_error_rad"] > self.reach_tol_rad
        info["ik_unreachable"] = unreachable
        self.T_cmd = self.ee_pose(q) if unreachable else T_target
        width_target = 0.0
        if self._tips:
            d = float(np.linalg.norm(kp.positions[4] - kp.positions[8]))
            u, saturated = aperture_fraction(d)
            info.update(human_aperture_m=d, saturated=saturated)
            width_target = self.min_width + u * (self.max_width - self.min_width)
            # The finger joints move the fingers linearly (prismatic): interpolate between the limits.
            lo, hi = self.robot.lower[self.finger_idx], self.robot.upper[self.finger_idx]
            q[self.finger_idx] = lo + u * (hi - lo)
        self.q = q
        error = np.array([ik["ik_position_error_m"], abs(self.width(q) - width_target)])
        return self._result(q, error, ("ee_position", "width"), delta, info)

    def _action_tail(self, q: np.ndarray) -> np.ndarray:
        return np.array([self.width(q)])

    def reset(self, q: np.ndarray | None = None) -> None:
        """Back to ``q`` (default: the home pose); the commanded pose becomes its end-effector pose."""
        super().reset(self.home if q is None else q)
        self.T_cmd = self.ee_pose(self.q)
