"""``SimulatedHuman``: a scripted expert's intent, performed by a simulated operator's hand and seen by a camera.

The operator produces a_h exactly as a real teleoperator reaches the SDK, so every layer is exercised:

1. **Intent, from the perceived scene.** Each step the operator looks at the scene and decides: the task's
   scripted expert, a policy of the observation, is applied to the *perceived* observation
   (:meth:`SimulatedHuman.perceive`): the robot's wrist where it *is* (``obs``'s observed pose, not the
   command) and the tracked objects with their separation from it misjudged in depth. The move is measured
   from where the wrist will be once the hand motions already made but not yet reached the robot have landed
   (the vision lag and its own reaction delay: an internal model of its own motions, a Smith predictor).
   Nothing is scripted ahead: whatever the shared command did, the operator goes on from where the robot is,
   as a human would by looking, so vision noise, dropouts, clipping, the tracker's drift and an assistant's
   corrections are taken in instead of integrating.
2. **The operator's failure modes** (:class:`~dexshare.operators.skill.SkillLevel`, one parameter each, with
   its source): reaction time (every decision is carried out ``reaction_time_s`` late; it is also the late
   reaction to a slip, which is seen, not felt), tracker drift of the estimated wrist pose, monocular depth
   misjudgement, grasp closure misjudged and early release (no haptic feedback), lapses of attention (no new
   decision for a while). The embodiment mismatch is the retargeting itself (step 5).
3. **The hand shape.** Hand tasks: the expert's 16 Allegro finger targets are projected on the segment
   ``HAND_OPEN -> HAND_CLOSED`` to a closure ``c`` in [0, 1] and the ``human_hand`` is posed
   ``(1 - c) open + c power``. Gripper tasks: the expert's width is turned into the thumb-index aperture that the
   :class:`~dexshare.retarget.gripper.GripperRetargeter` maps back to that width (its linear map inverted), and
   the hand is posed on the ``pinch <-> open`` interpolation that has that aperture (a table of the model's
   apertures, inverted; an aperture beyond the open hand's is saturated and flagged in ``info``).
4. **The camera.** The hand is placed in a fixed camera frame, :data:`T_WORLD_CAMERA`, and passed through
   :class:`~dexshare.hand.synthetic.SyntheticHand`'s vision errors (:class:`VisionNoise`: jitter, dropouts, depth
   bias, lag), calibrated from the real video with ``noise="calibrated"`` (``dexshare calibrate``).
5. **The SDK.** The delivered camera-frame keypoints are canonicalised from the noisy points (the estimated wrist
   frame) and retargeted by the SDK's own retargeter (``load_retargeter(task.spec.robot)``), whose wrist delta is
   the change of the estimated wrist pose rotated into the world (``WristDelta(R_world_ref=R_world_camera)``).
   On a dropout a :class:`~dexshare.hand.filters.TrackingGuard` holds the fingers, ``dp = dr = 0``, the wrist
   delta restarts on re-acquisition without a jump, and ``info["tracking_lost"]`` says so.

The operator's hand workspace is registered to the robot's: the hand starts at the robot's commanded wrist
position, with the canonical wrist frame oriented as the robot's wrist (``R_wrist_human`` from the robot's
``R_palm_human``), so that a hand motion of 1 cm moves the robot 1 cm (``WristDelta``'s scale 1).

Skill levels (:data:`SKILL_LEVELS`, :func:`resolve_skill`): the vision noise is calibrated from the real
video; the failure modes' severity of ``typical`` is fitted per task, without assistance, to the measured
success of human teleoperators without assistance (``dexshare calibrate operator``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.hand.synthetic import VisionNoise
from dexshare.operators.base import Operator, OperatorAction
from dexshare.operators.skill import (
    EXPERT,
    MAX_SEVERITY,
    NOVICE_FACTOR,
    VIEW_DIR_WORLD,
    FailureModes,
    SkillLevel,
    at_severity,
    calibrated_severity,
)

if TYPE_CHECKING:
    from dexshare.retarget.base import Retargeter
    from dexshare.sim.base import Expert, Task

__all__ = [
    "SKILL_LEVELS",
    "T_WORLD_CAMERA",
    "SimulatedHuman",
    "SkillLevel",
    "gripper_aperture_table",
    "resolve_skill",
]

#: Pose of the operator's camera in the world [m]: 0.9 m above the table origin, looking straight down
#: (camera z = -world z), image x along world +x, image y along world -y. The operator's hand, which starts at
#: the robot's commanded wrist (0.2-0.3 m above the table), is 0.6-0.7 m in front of the lens, palm (hand tasks)
#: or knuckles (gripper tasks) towards it: a webcam on a stand over a desk.
T_WORLD_CAMERA = np.array(
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 0.9],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


#: The named skill levels: ``expert`` (fixed, :data:`~dexshare.operators.skill.EXPERT`), ``typical`` (fitted
#: per task to the unassisted human baseline, ``dexshare calibrate operator``) and ``novice`` (1.5 x the typical
#: severity, reaction 300 ms); see :func:`resolve_skill`.
SKILL_LEVELS: tuple[str, ...] = ("expert", "typical", "novice")


def resolve_skill(skill: str | SkillLevel, task_name: str) -> SkillLevel:
    """The :class:`SkillLevel` a name stands for on ``task_name`` (a :class:`SkillLevel` is returned as is)."""
    if isinstance(skill, SkillLevel):
        return skill
    if not isinstance(skill, str) or skill not in SKILL_LEVELS:
        raise UnknownChoiceError("skill level", skill, SKILL_LEVELS)
    if skill == "expert":
        return EXPERT
    severity = calibrated_severity(task_name)
    if skill == "typical":
        return at_severity(severity, "typical")
    return at_severity(min(NOVICE_FACTOR * severity, MAX_SEVERITY), "novice", reaction_time_s=0.3)


def gripper_aperture_table(n: int = 201) -> tuple[np.ndarray, np.ndarray]:
    """``(s, aperture_m)``: thumb-index tip distance [m] of the ``human_hand`` posed ``(1 - s) pinch + s open``.

    The aperture increases with ``s`` (checked); :class:`SimulatedHuman` inverts this table.
    """
    from dexshare.hand.synthetic import SyntheticHand, pose_q

    hand = SyntheticHand()
    pinch, opened = pose_q("pinch"), pose_q("open")
    s = np.linspace(0.0, 1.0, n)
    d = np.array(
        [np.linalg.norm(np.subtract(*hand.clean_keypoints((1 - x) * pinch + x * opened).positions[[4, 8]])) for x in s]
    )
    if np.any(np.diff(d) <= 0):
        raise InvalidFieldError("human_hand pinch->open apertures", d.round(4).tolist(), "strictly increasing")
    return s, d


def _pose(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


class SimulatedHuman(Operator):
    """A simulated teleoperator whose hand performs a task's scripted expert (see the module docstring).

    Args:
        task: the task (a :class:`~dexshare.sim.base.Task` or its registry name); the operator asks its expert
            (``task.make_expert()``) for the intent and retargets for ``task.spec.robot``.
        skill: ``"expert"``, ``"typical"``, ``"novice"`` (:data:`SKILL_LEVELS`, :func:`resolve_skill`) or a
            :class:`SkillLevel`.
        noise: the camera's :class:`VisionNoise`, ``"calibrated"`` (the values measured on the real video,
            ``dexshare/hand/calibration.json``, lag converted to control steps), or ``None`` (a perfect camera).
        seed: the operator's own seed; ``reset(seed)`` mixes it with the episode seed.
        retarget_method: the retargeting method (default: the robot kind's default, ``vector`` / ``gripper``).
        blend_frames: frames over which the :class:`~dexshare.hand.filters.TrackingGuard` blends the fingers
            back after a dropout.

    ``act(obs, info)`` needs the task's ``obs`` (the expert decides from it) and ``info`` (``T_world_wrist_cmd``
    and ``fingers_cmd``, where the operator's hand starts). ``info`` of the result: ``phase`` (the expert's),
    ``tracking_lost``, ``lost_frames``, ``reacquiring``, ``intent`` (the expert's action on the perceived scene;
    zero motion during a lapse), ``decision`` (the intent as the hand will carry it out: closure shortfall,
    early release), ``attending`` (False in a lapse), ``early_release``, ``closure_shortfall``, ``depth_error``,
    ``drift_m`` / ``drift_rad`` (the tracker drift, camera axes), ``wrist_error_m`` (estimated minus true wrist
    position, camera frame [m]), ``closure`` (hand tasks) or ``aperture_m`` and ``aperture_saturated`` (gripper
    tasks), ``retarget_error_m``, ``skill``, ``step``.

    """

    name = "simulated_human"

    def __init__(
        self,
        task: Task | str,
        skill: str | SkillLevel = "expert",
        noise: VisionNoise | str | None = "calibrated",
        seed: int = 0,
        retarget_method: str | None = None,
        blend_frames: int = 3,
    ) -> None:
        from dexshare.hand.filters import TrackingGuard
        from dexshare.sim import make
        from dexshare.sim.base import Task

        if isinstance(task, str):
            task = make(task)
        if not isinstance(task, Task):
            raise InvalidFieldError("task", type(task).__name__, "a dexshare.sim Task or a registered task name")
        if not isinstance(skill, (str, SkillLevel)):
            raise InvalidFieldError("skill", skill, f"one of {list(SKILL_LEVELS)} or a SkillLevel")
        skill = resolve_skill(skill, task.spec.name)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidFieldError("seed", seed, "a non-negative integer")
        super().__init__(task.spec.action_size)
        self.task_name = task.spec.name
        self._spec = task.spec
        self.control_hz = float(task.spec.control_hz)
        self.dt = 1.0 / self.control_hz
        self.skill = skill
        self.failures = FailureModes(skill, self.control_hz)
        self.reaction_steps = skill.reaction_steps(self.control_hz)
        self._obs_layout = task.spec.obs_layout
        names = {n for n, _ in task.spec.obs_layout}
        #: tracked world points of ``obs`` (those with a ``<name>_from_wrist`` twin): what depth is misjudged on.
        self._points = tuple(n for n, k in task.spec.obs_layout if k == 3 and f"{n}_from_wrist" in names)
        self.noise = self._noise(noise)
        self.seed = int(seed)
        self.expert: Expert = task.make_expert()
        #: the box [m] the expert accepts tracked points in (perceived points are kept inside it).
        self._space_lo = np.asarray(getattr(self.expert, "ws_lo", np.full(3, -np.inf)), dtype=float)
        self._space_hi = np.asarray(getattr(self.expert, "ws_hi", np.full(3, np.inf)), dtype=float)
        self._retarget_args = (task.spec.robot, retarget_method)
        self.retargeter = self._make_retargeter()
        self.robot = self.retargeter.robot
        self.is_hand = self.robot.kind == "hand"
        self.guard = TrackingGuard(blend_frames)
        T = self.robot.fk(self.robot.neutral(), [self.robot.config.wrist_frame, self.robot.config.palm_frame])
        R_wrist_palm = T[self.robot.config.wrist_frame][:3, :3].T @ T[self.robot.config.palm_frame][:3, :3]
        #: orientation of the human canonical wrist frame in the robot's wrist frame.
        self.R_wrist_human = R_wrist_palm @ self.robot.R_palm_human
        self.T_camera_world = np.linalg.inv(T_WORLD_CAMERA)
        from dexshare.hand.synthetic import pose_q

        if self.is_hand:
            from dexshare.sim.tasks.hand_grasp import HAND_CLOSED, HAND_OPEN

            self._f_open, self._f_closed = HAND_OPEN.copy(), HAND_CLOSED.copy()
            self._q_a, self._q_b = pose_q("open"), pose_q("power")  # closure 0 -> 1
        else:
            from dexshare.retarget.gripper import CLOSED_M, OPEN_M

            self._closed_m, self._open_m = CLOSED_M, OPEN_M
            self._q_a, self._q_b = pose_q("pinch"), pose_q("open")  # s 0 -> 1
            self._s_table, self._d_table = gripper_aperture_table()
            self._w_min = float(getattr(self.retargeter, "min_width", 0.0))
            self._w_max = float(getattr(self.retargeter, "max_width", 0.0))
            if not self._w_max > self._w_min:
                raise InvalidFieldError("gripper widths", (self._w_min, self._w_max), "max_width > min_width [m]")
        self._episode_ready = False

    # -------------------------------------------------------------------------------------- configuration
    def _make_retargeter(self) -> Retargeter:
        """The SDK's retargeter for the task's robot, its wrist delta rotated from the camera into the world."""
        from dexshare.retarget import load_retargeter
        from dexshare.retarget.wrist import WristDelta

        retargeter = load_retargeter(*self._retarget_args)
        retargeter.wrist = WristDelta(R_world_ref=T_WORLD_CAMERA[:3, :3])
        return retargeter

    def _noise(self, noise: VisionNoise | str | None) -> VisionNoise:
        if noise is None:
            return VisionNoise()
        if isinstance(noise, VisionNoise):
            return noise
        if noise == "calibrated":
            from dexshare.hand.calibration import calibrated_noise

            return calibrated_noise(self.control_hz)
        raise InvalidFieldError("noise", noise, "a VisionNoise, 'calibrated' or None (no vision noise)")

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description: task, skill parameters, vision noise, camera pose."""
        return {
            "operator": self.name,
            "task": self.task_name,
            "skill": asdict(self.skill),
            "noise": asdict(self.noise),
            "T_world_camera": T_WORLD_CAMERA.tolist(),
            "retarget_method": self.retargeter.method,
        }

    # -------------------------------------------------------------------------------------- finger intent
    def finger_pose(self, command: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The ``human_hand`` joints that render a robot finger command, and what was done (closure / aperture)."""
        cmd = np.asarray(command, dtype=float).reshape(-1)
        if self.is_hand:
            seg = self._f_closed - self._f_open
            c_raw = float((cmd - self._f_open) @ seg / (seg @ seg))
            c = min(max(c_raw, 0.0), 1.0)
            return (1 - c) * self._q_a + c * self._q_b, {"closure": c, "closure_saturated": c != c_raw}
        u = (float(cmd[0]) - self._w_min) / (self._w_max - self._w_min)
        d = self._closed_m + min(max(u, 0.0), 1.0) * (self._open_m - self._closed_m)
        saturated = not self._d_table[0] <= d <= self._d_table[-1]
        s = float(np.interp(d, self._d_table, self._s_table))
        return (1 - s) * self._q_a + s * self._q_b, {"aperture_m": d, "aperture_saturated": saturated}

    # -------------------------------------------------------------------------------------- episode
    def _reset(self, seed: int | None) -> None:
        from dexshare.hand.synthetic import SyntheticHand

        ss = np.random.SeedSequence([self.seed, 0 if seed is None else seed + 1] if seed is not None else None)
        hand_ss, motor_ss = ss.spawn(2)
        self.hand = SyntheticHand("right", self.noise, seed=int(hand_ss.generate_state(1)[0]), fps=self.control_hz)
        self.rng = np.random.default_rng(motor_ss)
        self.failures.reset(self.rng)
        self.expert.reset()
        # A fresh retargeter per episode: its solver carries state between frames (e.g. the LM damping) that
        # ``Retargeter.reset`` does not clear, and an episode must depend on (seed, episode seed) only.
        self.retargeter = self._make_retargeter()
        self.guard.reset()
        self._pending: deque[np.ndarray] = deque()
        self._applied: deque[np.ndarray] = deque(maxlen=self.noise.lag_frames)
        self._t = 0
        self._episode_ready = False

    def _start(self, info: Mapping[str, Any]) -> None:
        """First step of an episode: the hand at the robot's pose, tracked for ``lag + 1`` frames beforehand."""
        T_cmd = np.asarray(info["T_world_wrist_cmd"], dtype=float)
        self.p_hand = T_cmd[:3, 3].copy()
        self.R_hand = T_cmd[:3, :3] @ self.R_wrist_human
        self.q_hand, self._finger_info = self.finger_pose(np.asarray(info["fingers_cmd"], dtype=float))
        for k in range(self.noise.lag_frames + 1):
            kp = self.hand.observe(self.q_hand, self._camera_wrist(), -(self.noise.lag_frames + 1 - k) * self.dt)
            if kp is not None:
                res = self.retargeter.retarget(kp)
                self.guard.update(res.action[6:])
            else:
                self.retargeter.wrist.reset()
        self._last_fingers = np.asarray(info["fingers_cmd"], dtype=float).reshape(-1).copy()
        self._episode_ready = True

    def _camera_wrist(self) -> np.ndarray:
        """The hand's wrist pose in the camera frame as the tracker estimates it: the true pose and its drift."""
        from dexshare.geometry import apply_pose_delta

        T = self.T_camera_world @ _pose(self.p_hand, self.R_hand)
        f = self.failures
        return apply_pose_delta(T, np.r_[f.drift_p, f.drift_r])

    def _true_camera_wrist(self) -> np.ndarray:
        """(3,) the hand's true wrist position in the camera frame [m]."""
        return (self.T_camera_world @ np.append(self.p_hand, 1.0))[:3]

    def _grip(self, intent: np.ndarray) -> tuple[np.ndarray, bool]:
        """The intent as a hand without touch carries it out, and whether it let go early.

        The finger command is moved towards open by the closure shortfall, or opened by an early release
        (:meth:`~dexshare.operators.skill.FailureModes.grip`).
        """
        out = intent.copy()
        cmd = intent[6:]
        if self.is_hand:
            seg = self._f_closed - self._f_open
            c = float(np.clip((cmd - self._f_open) @ seg / (seg @ seg), 0.0, 1.0))
            c2, released = self.failures.grip(c)
            if c2 != c:
                out[6:] = self._f_open + (cmd - self._f_open) * (c2 / c) if c > 0 else self._f_open
            return out, released
        span = self._w_max - self._w_min
        c = float(np.clip(1.0 - (float(cmd[0]) - self._w_min) / span, 0.0, 1.0))
        c2, released = self.failures.grip(c)
        if c2 != c:
            out[6] = self._w_min + (1.0 - c2) * span
        return out, released

    def _in_flight(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A wrist pose advanced by the operator's motions that have not reached the robot yet (its internal model)."""
        from dexshare.geometry import apply_pose_delta_pr

        for m in (*self._applied, *self._pending):
            p, R = apply_pose_delta_pr(p, R, m[:6])
        return p, R

    def _belief(self, T_cmd: np.ndarray) -> np.ndarray:
        """Where the operator believes the robot's command will be once its motions in flight have arrived."""
        p, R = self._in_flight(T_cmd[:3, 3].copy(), T_cmd[:3, :3].copy())
        return _pose(p, R)

    def perceive(self, obs: Any) -> np.ndarray:
        """The scene as the operator sees it: ``obs`` with its depth misjudged (the wrist where it is seen).

        The tracked points' separation from the seen wrist along the line of sight is ``(1 + depth_e)`` times
        the true one (kept inside the task's object space; a point truly outside it is left as it is, for the
        expert to refuse). Every ``<name>_from_wrist`` segment is recomputed
        from the perceived point, so the perceived scene is a consistent observation of the task.
        """
        from dexshare.sim.rotations import quat_to_mat

        o = np.asarray(obs, dtype=float).reshape(-1).copy()
        at: dict[str, slice] = {}
        i = 0
        for name, size in self._obs_layout:
            at[name] = slice(i, i + size)
            i += size
        if o.shape != (i,):
            return o  # not this task's observation: the expert names the error
        self._seen_p = o[at["wrist_pos"]].copy()
        self._seen_R = quat_to_mat(o[at["wrist_quat"]])
        p = self._seen_p
        e, v = self.failures.depth_e, VIEW_DIR_WORLD
        if e == 0.0:
            return o  # seen as it is, bit for bit
        for name in self._points:
            x = o[at[name]]
            if np.all(x >= self._space_lo) and np.all(x <= self._space_hi):  # else the expert names the error
                x = np.clip(x + e * float((x - p) @ v) * v, self._space_lo, self._space_hi)  # none under the table
            o[at[name]] = x
            o[at[f"{name}_from_wrist"]] = x - p
        return o

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        from dexshare.geometry import apply_pose_delta_pr

        for key in ("T_world_wrist_cmd", "fingers_cmd"):
            if key not in info:
                raise InvalidFieldError("info", sorted(info), f"the task's step info with {key!r} (pass task info)")
        if not self._episode_ready:
            self._start(info)
        f = self.failures
        # 1. intent: the expert applied to the perceived scene (the robot's wrist where it is, the objects'
        #    separation from it misjudged in depth), its move measured from where the wrist will be once the
        #    motions in flight land; unless attention lapses: then the hand holds still, fingers kept
        from dexshare.sim.experts import ReactiveExpert

        attending = f.attending()
        if attending:
            scene = self.perceive(obs)
            if isinstance(self.expert, ReactiveExpert):
                T_ahead = _pose(*self._in_flight(self._seen_p, self._seen_R))
                intent = np.asarray(self.expert.act(scene, dict(info), T_world_wrist=T_ahead), dtype=np.float64)
            else:  # an expert that reads the command from ``info``: the believed command
                T_belief = self._belief(np.asarray(info["T_world_wrist_cmd"], dtype=float))
                intent = np.asarray(self.expert.act(scene, {**info, "T_world_wrist_cmd": T_belief}), dtype=float)
            decision, released = self._grip(intent)
        else:
            intent = np.concatenate([np.zeros(6), self._last_fingers])
            decision, released = intent.copy(), False
        self._last_fingers = decision[6:].copy()
        self._pending.append(decision)
        # 2. the hand carries out the decision of reaction_steps ago; the tracker drift wanders on
        moved = np.zeros(6)
        if len(self._pending) > self.reaction_steps:
            done = self._pending.popleft()
            moved = done[:6]
            self.p_hand, self.R_hand = apply_pose_delta_pr(self.p_hand, self.R_hand, done[:6])
            self.q_hand, self._finger_info = self.finger_pose(done[6:])
        if self._applied.maxlen:
            self._applied.append(moved)
        f.step_drift()
        sk = self.skill
        # 3-4. the camera sees the hand (vision noise, lag, dropouts)
        kp = self.hand.observe(self.q_hand, self._camera_wrist(), self._t * self.dt)
        # 5. the SDK: canonicalise the estimated frame, retarget, hold on a dropout
        out: dict[str, Any] = {"phase": self.expert.phase, "skill": sk.name, "step": self._t}
        if kp is None:
            self.retargeter.wrist.reset()  # re-acquisition without a jump
            tail, guard_info = self.guard.update(None)
            if tail is None:  # lost before any frame was seen: the robot's own command
                tail = np.asarray(info["fingers_cmd"], dtype=float).reshape(-1)
                out["no_frame_yet"] = True
            delta = np.zeros(6)
            seen = None
            out["retarget_error_m"] = None
        else:
            res = self.retargeter.retarget(kp)
            held, guard_info = self.guard.update(res.action[6:])
            tail = res.action[6:] if held is None else held  # a fresh command always gives one
            delta = res.action[:6]
            wrist = kp.to_wrist()
            seen = wrist.positions
            out["wrist_error_m"] = kp.positions[0] - self._true_camera_wrist()
            out["retarget_error_m"] = float(np.mean(res.error)) if res.error.size else 0.0
            out["degenerate_frame"] = bool(wrist.info.get("degenerate_frame", False))
            if "saturated" in res.info:
                out["retarget_saturated"] = bool(res.info["saturated"])
        out.update(guard_info)
        out.update(self._finger_info)
        out.update(
            intent=intent.copy(),
            decision=decision.copy(),
            attending=attending,
            early_release=released,
            closure_shortfall=f.closure_u if f.grasping else 0.0,
            depth_error=f.depth_e,
            drift_m=f.drift_p.copy(),
            drift_rad=f.drift_r.copy(),
        )
        self._t += 1
        return OperatorAction(np.concatenate([delta, tail]), seen, out)
