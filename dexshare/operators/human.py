"""``SimulatedHuman``: a scripted expert's intent, performed by a simulated operator's hand and seen by a camera.

The operator produces a_h exactly as a real teleoperator reaches the SDK, so every layer is exercised:

1. **Intent.** Each step the task's scripted expert, a policy of the observation, is applied to the scene as
   the operator perceives it and says what it would do next: a wrist delta and a finger command.
2. **The operator's hand in the world.** The operator watches the robot: it perceives the objects where they
   are and the robot's wrist where it *is* (``obs``'s observed wrist pose, not the command), advanced by the
   misjudged by a per-episode *perceptual offset*. The expert decides on that perceived scene
   (:func:`~dexshare.sim.experts.with_wrist`) and measures its move from where the wrist will be once the hand
   motions already made but not yet reached the robot have landed (the vision lag and its own reaction delay:
   an internal model of its own motions, a Smith predictor); that move is the one the operator makes with its
   hand. So whatever the shared command did, the operator goes
   on from where the robot is: vision noise, dropouts, clipping and an assistant's corrections are taken in
   as a human would, by looking, instead of integrating into drift. The hand pose also wanders by a smooth
   *motor drift* the operator does not notice (an Ornstein-Uhlenbeck process), and every decision is carried
   out ``reaction_steps`` steps late.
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

Skill levels (:data:`SKILL_LEVELS`) are *assumed*, not calibrated (there is no recording of an operator's motor
behaviour in this project); see :class:`SkillLevel` for each parameter. Only the vision noise is calibrated.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.hand.synthetic import VisionNoise
from dexshare.operators.base import Operator, OperatorAction

if TYPE_CHECKING:
    from dexshare.retarget.base import Retargeter
    from dexshare.sim.base import Expert, Task

__all__ = [
    "SKILL_LEVELS",
    "T_WORLD_CAMERA",
    "SimulatedHuman",
    "SkillLevel",
    "gripper_aperture_table",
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


@dataclass(frozen=True)
class SkillLevel:
    """The operator's motor and perceptual imperfections (on top of the camera's vision noise).

    Attributes:
        name: label reported in ``info["skill"]``.
        drift_pos_m: stationary standard deviation [m] per world axis of a smooth Ornstein-Uhlenbeck drift of
            the hand's position that the operator does not perceive (an unsupported hand held in the air).
        drift_rot_rad: the same for the hand's orientation [rad] per world axis (a rotation vector).
        drift_tau_s: correlation time [s] of both drifts.
        offset_xy_m: standard deviation [m] of a per-episode perceptual offset along world x and y: where the
            operator believes the robot is relative to the scene, drawn at reset (e.g. judging depth on a
            monitor); the operator's targets are off by minus this offset for the whole episode.
        offset_z_m: the same along world z [m].
        reaction_steps: control steps between a decision and the hand carrying it out (visuomotor delay); the
            operator's internal model accounts for its own motions in flight, so this delays the whole
            behaviour rather than making the loop oscillate.

    """

    name: str = "custom"
    drift_pos_m: float = 0.0
    drift_rot_rad: float = 0.0
    drift_tau_s: float = 1.0
    offset_xy_m: float = 0.0
    offset_z_m: float = 0.0
    reaction_steps: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidFieldError("name", self.name, "a non-empty string")
        for field_name in ("drift_pos_m", "drift_rot_rad", "offset_xy_m", "offset_z_m"):
            value = getattr(self, field_name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not (np.isfinite(value) and value >= 0)
            ):
                raise InvalidFieldError(field_name, value, "a finite standard deviation >= 0")
        tau = self.drift_tau_s
        if isinstance(tau, bool) or not isinstance(tau, (int, float)) or not (np.isfinite(tau) and tau > 0):
            raise InvalidFieldError("drift_tau_s", tau, "a positive correlation time [s]")
        steps = self.reaction_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise InvalidFieldError("reaction_steps", steps, "an integer >= 0 [control steps]")


#: The two named skill levels (assumed values, see the module docstring). ``expert``: a trained operator,
#: steady hand (2 mm, 0.01 rad drift), 3 mm / 2 mm perceptual offset, 150 ms visuomotor delay at 20 Hz.
#: ``novice``: a first-time operator, 8 mm / 0.04 rad drift, 1.5 cm / 8 mm offset, 250 ms delay.
SKILL_LEVELS: dict[str, SkillLevel] = {
    "expert": SkillLevel("expert", 0.002, 0.01, 1.0, 0.003, 0.002, 3),
    "novice": SkillLevel("novice", 0.008, 0.04, 1.0, 0.015, 0.008, 5),
}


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
        skill: ``"expert"``, ``"novice"`` (:data:`SKILL_LEVELS`) or a :class:`SkillLevel`.
        noise: the camera's :class:`VisionNoise`, ``"calibrated"`` (the values measured on the real video,
            ``dexshare/learn/calibration.json``, lag converted to control steps), or ``None`` (a perfect camera).
        seed: the operator's own seed; ``reset(seed)`` mixes it with the episode seed.
        retarget_method: the retargeting method (default: the robot kind's default, ``vector`` / ``gripper``).
        blend_frames: frames over which the :class:`~dexshare.hand.filters.TrackingGuard` blends the fingers
            back after a dropout.

    ``act(obs, info)`` needs the task's ``obs`` (the expert decides from it) and ``info`` (``T_world_wrist_cmd``
    and ``fingers_cmd``, where the operator's hand starts). ``info`` of the result: ``phase`` (the expert's),
    ``tracking_lost``,
    ``lost_frames``, ``reacquiring``, ``intent`` (the expert's action on the perceived scene), ``closure``
    (hand tasks) or ``aperture_m`` and ``aperture_saturated`` (gripper tasks), ``perceptual_offset_m``,
    ``drift_m``, ``drift_rad``, ``retarget_error_m``, ``skill``, ``step``.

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
        if isinstance(skill, str):
            if skill not in SKILL_LEVELS:
                raise UnknownChoiceError("skill level", skill, SKILL_LEVELS)
            skill = SKILL_LEVELS[skill]
        if not isinstance(skill, SkillLevel):
            raise InvalidFieldError("skill", skill, f"one of {sorted(SKILL_LEVELS)} or a SkillLevel")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidFieldError("seed", seed, "a non-negative integer")
        super().__init__(task.spec.action_size)
        self.task_name = task.spec.name
        self._spec = task.spec
        self.control_hz = float(task.spec.control_hz)
        self.dt = 1.0 / self.control_hz
        self.skill = skill
        self.noise = self._noise(noise)
        self.seed = int(seed)
        self.expert: Expert = task.make_expert()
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
        sk = self.skill
        self.offset = self.rng.normal(0.0, 1.0, 3) * np.array([sk.offset_xy_m, sk.offset_xy_m, sk.offset_z_m])
        self.drift_p = self.rng.normal(0.0, 1.0, 3) * sk.drift_pos_m  # start in the stationary distribution
        self.drift_r = self.rng.normal(0.0, 1.0, 3) * sk.drift_rot_rad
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
        self._episode_ready = True

    def _camera_wrist(self) -> np.ndarray:
        from dexshare.sim.rotations import so3_exp

        T_world_hand = _pose(self.p_hand + self.drift_p, so3_exp(self.drift_r) @ self.R_hand)
        return self.T_camera_world @ T_world_hand

    def _belief(self, T_wrist: np.ndarray) -> np.ndarray:
        """Where the operator believes the robot's wrist will be once its motions in flight have arrived."""
        from dexshare.sim.rotations import so3_exp

        p, R = T_wrist[:3, 3] + self.offset, T_wrist[:3, :3]
        for m in (*self._applied, *self._pending):
            p = p + m[:3]
            R = so3_exp(m[3:6]) @ R
        return _pose(p, R)

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        from dexshare.sim.rotations import so3_exp

        for key in ("T_world_wrist_cmd", "fingers_cmd"):
            if key not in info:
                raise InvalidFieldError("info", sorted(info), f"the task's step info with {key!r} (pass task info)")
        if not self._episode_ready:
            self._start(info)
        # 1. intent: the expert applied to the perceived scene (the robot's wrist where it is, misjudged by the
        #    perceptual offset); the move measured from where the wrist will be once the motions in flight land
        from dexshare.sim.experts import ReactiveExpert, Scene, with_wrist

        now = Scene(np.asarray(obs, dtype=np.float64).reshape(-1), self._spec)
        perceived = with_wrist(obs, self._spec, now.p + self.offset)
        T_ahead = self._belief(_pose(now.p, now.R))
        if isinstance(self.expert, ReactiveExpert):
            intent = np.asarray(self.expert.act(perceived, dict(info), T_world_wrist=T_ahead), dtype=np.float64)
        else:
            intent = np.asarray(self.expert.act(perceived, dict(info)), dtype=np.float64)
        self._pending.append(intent)
        # 2. the hand carries out the decision of reaction_steps ago; the drift wanders on
        moved = np.zeros(6)
        if len(self._pending) > self.skill.reaction_steps:
            decision = self._pending.popleft()
            moved = decision[:6]
            self.p_hand = self.p_hand + decision[:3]
            self.R_hand = so3_exp(decision[3:6]) @ self.R_hand
            self.q_hand, self._finger_info = self.finger_pose(decision[6:])
        if self._applied.maxlen:
            self._applied.append(moved)
        sk = self.skill
        rho = float(np.exp(-self.dt / sk.drift_tau_s))
        kick = np.sqrt(1.0 - rho * rho)
        self.drift_p = rho * self.drift_p + kick * sk.drift_pos_m * self.rng.normal(0.0, 1.0, 3)
        self.drift_r = rho * self.drift_r + kick * sk.drift_rot_rad * self.rng.normal(0.0, 1.0, 3)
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
            out["retarget_error_m"] = float(np.mean(res.error)) if res.error.size else 0.0
            out["degenerate_frame"] = bool(wrist.info.get("degenerate_frame", False))
            if "saturated" in res.info:
                out["retarget_saturated"] = bool(res.info["saturated"])
        out.update(guard_info)
        out.update(self._finger_info)
        out.update(
            intent=intent.copy(),
            perceptual_offset_m=self.offset.copy(),
            drift_m=self.drift_p.copy(),
            drift_rad=self.drift_r.copy(),
        )
        self._t += 1
        return OperatorAction(np.concatenate([delta, tail]), seen, out)
