"""``MujocoTask``: what every built-in task shares (model building, actions, stepping, observations, rendering).

Control: the action sets the commanded wrist pose ``p_cmd' = p_cmd + dp``, ``R_cmd' = exp([dr]x) R_cmd`` (world
frame, the robot's ``wrist_frame``: ``palm_link`` of the Allegro, ``panda_hand`` of the Panda gripper) and the
finger targets (16 joint angles of the hand, or the gripper width = 2 x finger joint). The mocap wrist target
moves linearly from the old to the new command over the physics steps of one control period; finger targets
go to position actuators. Default rates: 20 Hz control, 500 Hz physics (25 physics steps per action).

Bounds: each component of ``dp`` within ``max_dp``, ``|dr| <= max_dr``, finger targets within the joint limits
(gripper width within [0, 2 x finger limit]), and the commanded wrist position within the task's workspace box.
By default an out-of-bounds part is clipped and named in ``info["clipped"]``; with ``strict_actions=True`` it
raises :class:`~dexshare.errors.InvalidActionError`. A wrong shape or a non-finite value always raises.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import numpy as np

from dexshare.errors import InvalidActionError, TaskNotResetError, UnknownChoiceError
from dexshare.extras import require
from dexshare.geometry import apply_pose_delta_pr, so3_exp
from dexshare.paths import assets_dir
from dexshare.sim.base import Task, TaskConfig, TaskSpec
from dexshare.sim.rotations import mat_to_quat
from dexshare.sim.scene import ROBOT_PREFIX, WRIST_TARGET, build_spec

_WARNING_NAMES = ("inertia", "contactfull", "constraintfull", "vgeomfull", "badqpos", "badqvel", "badqacc")


class MujocoTask(Task):
    """Base of the built-in MuJoCo tasks; a task subclass sets the class attributes and the ``_task_*`` hooks.

    Class attributes:
        task_name, robot_name, description: registry name, robot registry name, one line.
        scene: the scene file, relative to ``assets/``.
        default_horizon: control steps per episode when ``config.horizon`` is 0.
        workspace: ``((x, y, z) low, (x, y, z) high)`` box [m] of the commanded wrist position.
        task_obs_layout: ``(name, size)`` segments of the task part of ``obs`` (after the robot part).
        relative_points: names of ``task_obs_layout`` segments that are world positions (size 3). Each is
            repeated at the end of ``obs`` relative to the wrist (``<name>_from_wrist`` = point − wrist_pos,
            world axes), so that a learned policy reads "how far to move" without subtracting two absolute
            positions itself.

    """

    task_name: ClassVar[str]
    robot_name: ClassVar[str]
    description: ClassVar[str]
    scene: ClassVar[str]
    default_horizon: ClassVar[int]
    workspace: ClassVar[tuple[tuple[float, float, float], tuple[float, float, float]]]
    task_obs_layout: ClassVar[tuple[tuple[str, int], ...]]
    relative_points: ClassVar[tuple[str, ...]] = ()
    #: ``(low, high)`` box [m] of the tracked object and fixture positions an expert accepts as a task state:
    #: on or above the table, within reach of the wrist's workspace (an object held at arm's length included).
    object_space: ClassVar[tuple[tuple[float, float, float], tuple[float, float, float]]] = (
        (-0.8, -0.8, -0.02),
        (0.8, 0.8, 0.8),
    )
    settle_steps: ClassVar[int] = 50

    def __init__(self, config: TaskConfig | None = None) -> None:
        mujoco = require("mujoco", extra="sim")

        self.config = config if config is not None else TaskConfig()
        spec, robot = build_spec(assets_dir() / self.scene, self.robot_name)
        self._edit_spec(spec)
        self.model = spec.compile()
        self.model.opt.timestep = self.config.physics_dt
        self.data = mujoco.MjData(self.model)
        self.robot = robot
        self.is_hand = robot.kind == "hand"
        self._root_body = self.model.body(ROBOT_PREFIX + robot.config.wrist_frame).id
        self._mocap = int(self.model.body(WRIST_TARGET).mocapid[0])
        self._free_qadr = int(self.model.joint(ROBOT_PREFIX + "wrist").qposadr[0])
        self._free_dadr = int(self.model.joint(ROBOT_PREFIX + "wrist").dofadr[0])
        self._finger_qadr = np.array(
            [self.model.joint(ROBOT_PREFIX + n).qposadr[0] for n in robot.joint_names], dtype=int
        )
        self._robot_geoms = {
            g for g in range(self.model.ngeom) if self.model.geom(g).name.startswith(ROBOT_PREFIX) or self._is_robot(g)
        }
        self._lower = robot.lower.copy()
        self._upper = robot.upper.copy()
        if not self.is_hand:  # the action is the width between the two fingers
            self._lower, self._upper = 2.0 * self._lower, 2.0 * self._upper
        robot_obs = [("wrist_pos", 3), ("wrist_quat", 4)]
        robot_obs.append(("finger_q", robot.nq) if self.is_hand else ("gripper_width", 1))
        action = [("dp", 3), ("dr", 3)]
        action.append(("q_fingers", robot.nq) if self.is_hand else ("width", 1))
        self.spec = TaskSpec(
            name=self.task_name,
            robot=self.robot_name,
            description=self.description,
            obs_layout=(*robot_obs, *self.task_obs_layout, *((f"{n}_from_wrist", 3) for n in self.relative_points)),
            action_layout=tuple(action),
            horizon=self.config.horizon or self.default_horizon,
            control_hz=float(self.config.control_hz),
            physics_hz=1.0 / self.config.physics_dt,
            max_dp=float(self.config.max_dp),
            max_dr=float(self.config.max_dr),
        )
        offsets, at = {}, 0
        for name, size in self.task_obs_layout:
            offsets[name] = (at, size)
            at += size
        for name in self.relative_points:
            if name not in offsets or offsets[name][1] != 3:
                valid = tuple(n for n, k in self.task_obs_layout if k == 3)
                raise UnknownChoiceError(
                    f"{self.task_name} relative point (a 3-D task_obs_layout segment)", name, valid
                )
        self._relative_offsets = [offsets[n][0] for n in self.relative_points]
        self._ws_lo = np.array(self.workspace[0], dtype=float)
        self._ws_hi = np.array(self.workspace[1], dtype=float)
        self._p_cmd = np.zeros(3)
        self._R_cmd = np.eye(3)
        self._q_cmd = np.zeros(self.action_size - 6)
        self._t = -1
        self._renderers: dict[tuple[int, int], Any] = {}
        self.rng = np.random.default_rng()

    def _is_robot(self, geom: int) -> bool:
        body = int(self.model.geom_bodyid[geom])
        return self.model.body(body).name.startswith(ROBOT_PREFIX)

    # ------------------------------------------------------------------------------------------ task hooks
    def _edit_spec(self, spec: Any) -> None:
        """Change the MjSpec before it is compiled (optional)."""

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Randomise objects and fixtures in ``self.model``/``self.data``; return the initial (p, R, q_fingers)."""
        raise NotImplementedError

    def _task_obs(self) -> np.ndarray:
        """The task part of ``obs`` (objects, fixtures), laid out as :attr:`task_obs_layout`."""
        raise NotImplementedError

    def _task_state(self) -> dict[str, Any]:
        """Privileged state for the expert (``info["state"]``)."""
        raise NotImplementedError

    def _task_success(self) -> bool:
        """Whether the task is solved, from physical state only."""
        raise NotImplementedError

    # ------------------------------------------------------------------------------------------ helpers
    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of a body."""
        b = self.model.body(name).id
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def site_pos(self, name: str) -> np.ndarray:
        """World position of a site."""
        return self.data.site(name).xpos.copy()

    def robot_contacts(self, geom_names: set[str]) -> bool:
        """Whether any robot geom touches any of the named geoms."""
        ids = {self.model.geom(n).id for n in geom_names}
        for c in self.data.contact[: self.data.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in ids and g2 in self._robot_geoms) or (g2 in ids and g1 in self._robot_geoms):
                return True
        return False

    def set_free_pose(self, joint: str, pos: np.ndarray, R: np.ndarray) -> None:
        """Place a free joint's body (initial states only)."""
        j = self.model.joint(joint)
        adr = int(j.qposadr[0])
        self.data.qpos[adr : adr + 3] = pos
        self.data.qpos[adr + 3 : adr + 7] = mat_to_quat(R)
        self.data.qvel[int(j.dofadr[0]) : int(j.dofadr[0]) + 6] = 0.0

    def wrist_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Actual world pose of the robot's wrist frame."""
        return self.data.xpos[self._root_body].copy(), self.data.xmat[self._root_body].reshape(3, 3).copy()

    def finger_q(self) -> np.ndarray:
        """Actual finger joint values (hand: 16 angles [rad]; gripper: the width [m])."""
        q = self.data.qpos[self._finger_qadr].copy()
        return q if self.is_hand else 2.0 * q

    # ------------------------------------------------------------------------------------------ API
    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode from a randomised initial state drawn from ``seed``; returns ``(obs, info)``."""
        import mujoco

        self.rng = np.random.default_rng(seed)
        mujoco.mj_resetData(self.model, self.data)
        p, R, q = self._task_reset(self.rng)
        self._p_cmd, self._R_cmd, self._q_cmd = np.array(p, dtype=float), np.array(R, dtype=float), np.array(q)
        self.data.qpos[self._free_qadr : self._free_qadr + 3] = self._p_cmd
        self.data.qpos[self._free_qadr + 3 : self._free_qadr + 7] = mat_to_quat(self._R_cmd)
        self.data.qpos[self._finger_qadr] = self._q_cmd if self.is_hand else self._q_cmd / 2.0
        self._apply_command(self._p_cmd, self._R_cmd)
        mujoco.mj_forward(self.model, self.data)
        for _ in range(self.settle_steps):  # let objects come to rest on their supports
            mujoco.mj_step(self.model, self.data)
        self._warnings0 = self.data.warning.number.copy()
        self._t = 0
        return self._obs(), self._info(())

    def _apply_command(self, p: np.ndarray, R: np.ndarray) -> None:
        self.data.mocap_pos[self._mocap] = p
        self.data.mocap_quat[self._mocap] = mat_to_quat(R)
        self.data.ctrl[:] = self._q_cmd if self.is_hand else self._q_cmd / 2.0

    def check_action(self, action: Any) -> tuple[np.ndarray, tuple[str, ...]]:
        """Validate an action; returns it (float64, within bounds) and the names of the parts clipped."""
        try:
            a = np.array(action, dtype=float)
        except (TypeError, ValueError):
            raise InvalidActionError(
                f"the action must be numbers, got {type(action).__name__}", task=self.name, action=action
            ) from None
        if a.shape != (self.action_size,):
            layout = ", ".join(f"{n} ({s})" for n, s in self.spec.action_layout)
            raise InvalidActionError(
                f"expected an action of shape ({self.action_size},) = [{layout}], got shape {a.shape}",
                task=self.name,
                action=action,
            )
        if not np.all(np.isfinite(a)):
            bad = [i for i in range(a.size) if not np.isfinite(a[i])]
            raise InvalidActionError(f"the action has non-finite values at indices {bad}", task=self.name, action=a)
        clipped = []
        max_dp, max_dr = self.config.max_dp, self.config.max_dr
        if np.any(np.abs(a[:3]) > max_dp + 1e-12):
            clipped.append("dp")
            a[:3] = np.clip(a[:3], -max_dp, max_dp)
        norm = float(np.linalg.norm(a[3:6]))
        if norm > max_dr + 1e-12:
            clipped.append("dr")
            a[3:6] *= max_dr / norm
        fingers = a[6:]
        if np.any(fingers < self._lower - 1e-9) or np.any(fingers > self._upper + 1e-9):
            clipped.append(self.spec.action_layout[2][0])
            a[6:] = np.clip(fingers, self._lower, self._upper)
        if clipped and self.config.strict_actions:
            raise InvalidActionError(
                f"action out of bounds in {clipped}: |dp_i| <= {max_dp} m, |dr| <= {max_dr} rad, "
                f"{self.spec.action_layout[2][0]} in [{self._lower.round(3).tolist()}, "
                f"{self._upper.round(3).tolist()}]",
                task=self.name,
                action=a,
            )
        return a, tuple(clipped)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action for one control period; returns ``(obs, reward, terminated, truncated, info)``.

        ``reward`` is 1.0 on success else 0.0; ``terminated`` is success; ``truncated`` is reaching the horizon.
        """
        import mujoco

        if self._t < 0:
            raise TaskNotResetError(f"task {self.name!r}: call reset() before step()")
        a, clipped = self.check_action(action)
        p_new, R_new = apply_pose_delta_pr(self._p_cmd, self._R_cmd, a[:6])
        if np.any(p_new < self._ws_lo) or np.any(p_new > self._ws_hi):
            if self.config.strict_actions:
                raise InvalidActionError(
                    f"the commanded wrist position {p_new.round(4).tolist()} leaves the workspace box "
                    f"[{self._ws_lo.tolist()}, {self._ws_hi.tolist()}]",
                    task=self.name,
                    action=a,
                )
            clipped = (*clipped, "workspace")
            p_new = np.clip(p_new, self._ws_lo, self._ws_hi)
        p_old, R_old = self._p_cmd, self._R_cmd
        self._p_cmd, self._R_cmd, self._q_cmd = p_new, R_new, a[6:].copy()
        n = self.config.substeps
        dr = a[3:6]
        for k in range(1, n + 1):
            s = k / n
            self._apply_command(p_old + s * (p_new - p_old), so3_exp(s * dr) @ R_old)
            mujoco.mj_step(self.model, self.data)
        self._t += 1
        info = self._info(clipped)
        success = bool(info["success"])
        truncated = self._t >= self.horizon and not success
        return self._obs(), float(success), success, truncated, info

    def _obs(self) -> np.ndarray:
        p, R = self.wrist_pose()
        fingers = self.finger_q()
        task = self._task_obs()
        rel = [task[i : i + 3] - p for i in self._relative_offsets]
        return np.concatenate([p, mat_to_quat(R), fingers, task, *rel]).astype(np.float32)

    def sim_warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised since the last reset (name -> count); empty when the simulation is sound."""
        counts = self.data.warning.number - self._warnings0
        return {name: int(c) for name, c in zip(_WARNING_NAMES, counts, strict=False) if c > 0}

    def _info(self, clipped: tuple[str, ...]) -> dict[str, Any]:
        p, R = self.wrist_pose()
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        T_cmd = np.eye(4)
        T_cmd[:3, :3], T_cmd[:3, 3] = self._R_cmd, self._p_cmd
        return {
            "success": self._task_success(),
            "clipped": clipped,
            "step": self._t,
            "time": float(self.data.time),
            "T_world_wrist": T,
            "T_world_wrist_cmd": T_cmd,
            "fingers_cmd": self._q_cmd.copy(),
            "sim_warnings": self.sim_warnings(),
            "state": self._task_state(),
        }

    def render(self, width: int = 640, height: int = 480, camera: str | None = None) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from a scene camera (``front``, ``side``, ``top``, ...).

        Offscreen through ``mujoco.Renderer``; ``MUJOCO_GL`` defaults to ``egl`` (headless).
        """
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco

        if self._t < 0:
            raise TaskNotResetError(f"task {self.name!r}: call reset() before render()")
        cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
        cam = camera if camera is not None else (cameras[0] if cameras else "")
        if cam not in cameras:
            raise UnknownChoiceError("camera", cam, cameras)
        key = (int(width), int(height))
        if key not in self._renderers:
            max_w, max_h = self.model.vis.global_.offwidth, self.model.vis.global_.offheight
            if not (16 <= key[0] <= max_w and 16 <= key[1] <= max_h):
                raise UnknownChoiceError("render size", key, [f"width in 16..{max_w}, height in 16..{max_h}"])
            self._renderers[key] = mujoco.Renderer(self.model, height=key[1], width=key[0])
        renderer = self._renderers[key]
        renderer.update_scene(self.data, camera=cam)
        return np.asarray(renderer.render(), dtype=np.uint8).copy()

    def close(self) -> None:
        """Release the renderers."""
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
