"""``SyntheticHand``: keypoints from the ``human_hand`` model, driven by finger flexion and wrist pose.

The hand's 21 keypoints are the forward kinematics of ``robots/human_hand`` (whose link frames are the
MediaPipe landmarks in the canonical wrist frame), placed in a camera frame by a wrist pose ``T_camera_wrist``.
Vision error models (:class:`VisionNoise`) make it behave like a camera estimator: jitter, dropouts (frames
reported as "no hand"), a depth bias along the camera's z, and lag (frames delivered late).
"""

from __future__ import annotations

import functools
import itertools
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.hand.estimator import HandEstimator, HandFrame
from dexshare.hand.keypoints import SIDES, HandKeypoints

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

POSE_NAMES = ("open", "pinch", "power")
_FINGER_ORDER = ("thumb", "index", "middle", "ring", "pinky")
#: Keypoints that do not define the canonical wrist frame (all but the wrist 0, index MCP 5, middle MCP 9).
FINGER_ONLY = tuple(i for i in range(21) if i not in (0, 5, 9))


@dataclass(frozen=True)
class VisionNoise:
    """Error models of a vision hand tracker.

    Attributes:
        jitter_m: standard deviation [m] of independent Gaussian noise on every keypoint coordinate.
        dropout_prob: probability in [0, 1) that a frame reports no hand.
        depth_bias_m: constant offset [m] added along the camera z (monocular depth error).
        lag_frames: frames of delay between the hand's motion and the keypoints delivered.
        finger_jitter_m: standard deviation [m] of further independent noise on the keypoints that do not define
            the wrist frame (:data:`FINGER_ONLY`: a tracker's palm base is steadier than its fingers).
        rigid_rot_rad: standard deviations [rad] about the hand's (true) wrist x, y, z axes of a rotation of the
            whole hand about its wrist, drawn per frame (the part of a tracker's error common to all keypoints).
        rigid_pos_m: standard deviations [m] along the camera x, y, z of a translation of the whole hand, drawn
            per frame (a monocular tracker's depth, z, is the noisiest).

    """

    jitter_m: float = 0.0
    dropout_prob: float = 0.0
    depth_bias_m: float = 0.0
    lag_frames: int = 0
    finger_jitter_m: float = 0.0
    rigid_rot_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rigid_pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.jitter_m) and self.jitter_m >= 0):
            raise InvalidFieldError("jitter_m", self.jitter_m, "a finite standard deviation >= 0 [m]")
        if not 0.0 <= self.dropout_prob < 1.0:
            raise InvalidFieldError("dropout_prob", self.dropout_prob, "a probability in [0, 1)")
        if not np.isfinite(self.depth_bias_m):
            raise InvalidFieldError("depth_bias_m", self.depth_bias_m, "a finite offset [m]")
        if not (np.isfinite(self.finger_jitter_m) and self.finger_jitter_m >= 0):
            raise InvalidFieldError("finger_jitter_m", self.finger_jitter_m, "a finite standard deviation >= 0 [m]")
        if not (isinstance(self.lag_frames, int) and self.lag_frames >= 0):
            raise InvalidFieldError("lag_frames", self.lag_frames, "an integer >= 0")
        for name in ("rigid_rot_rad", "rigid_pos_m"):
            value = getattr(self, name)
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                arr = np.full(1, np.nan)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise InvalidFieldError(name, value, "three finite standard deviations >= 0 (x, y, z)")
            object.__setattr__(self, name, tuple(float(v) for v in arr))


@functools.lru_cache(maxsize=1)
def _human_hand() -> RobotModel:
    from dexshare.robot import load_robot

    return load_robot("human_hand")


def _joint(hand: RobotModel, name: str) -> int:
    return hand.joint_names.index(name)


@functools.lru_cache(maxsize=1)
def _poses() -> dict[str, np.ndarray]:
    """The named poses as human_hand joint vectors; the pinch's thumb is solved to touch the index tip."""
    from scipy.optimize import least_squares

    hand = _human_hand()
    open_q = hand.neutral()
    power = open_q.copy()
    for finger, (mcp, pip, dip) in {
        "index": (1.25, 1.5, 0.9),
        "middle": (1.3, 1.6, 0.95),
        "ring": (1.3, 1.6, 0.95),
        "pinky": (1.3, 1.55, 0.9),
    }.items():
        power[_joint(hand, f"{finger}_mcp_flex_joint")] = mcp
        power[_joint(hand, f"{finger}_pip_joint")] = pip
        power[_joint(hand, f"{finger}_dip_joint")] = dip
    for name, value in {"cmc_abd": 0.9, "cmc_flex": 0.5, "mcp": 0.6, "ip": 0.7}.items():
        power[_joint(hand, f"thumb_{name}_joint")] = value
    pinch = open_q.copy()
    for name, value in {"mcp_flex": 0.55, "pip": 0.75, "dip": 0.45}.items():
        pinch[_joint(hand, f"index_{name}_joint")] = value
    for finger in ("middle", "ring", "pinky"):  # the other fingers relax a little
        pinch[_joint(hand, f"{finger}_mcp_flex_joint")] = 0.25
        pinch[_joint(hand, f"{finger}_pip_joint")] = 0.3
    thumb = [_joint(hand, f"thumb_{n}_joint") for n in ("cmc_abd", "cmc_flex", "mcp", "ip")]

    def gap(x: np.ndarray) -> np.ndarray:
        q = pinch.copy()
        q[thumb] = x
        p = hand.frame_positions(q, ["thumb_tip", "index_finger_tip"])
        return p[0] - p[1]

    x0 = np.clip(np.array([0.6, 0.3, 0.3, 0.3]), hand.lower[thumb], hand.upper[thumb])
    sol = least_squares(gap, x0, bounds=(hand.lower[thumb], hand.upper[thumb]))
    pinch[thumb] = sol.x
    return {"open": open_q, "pinch": pinch, "power": power}


def pose_q(name: str) -> np.ndarray:
    """The ``human_hand`` joint vector of a named pose: ``open``, ``pinch`` (thumb tip on index tip), ``power``."""
    poses = _poses()
    if name not in poses:
        raise UnknownChoiceError("hand pose", name, POSE_NAMES)
    return poses[name].copy()


def flexion_q(flexion: Sequence[float] | np.ndarray) -> np.ndarray:
    """``human_hand`` joints from five flexions in [0, 1] (thumb..pinky): 0 open, 1 the power grasp's finger."""
    f = np.asarray(flexion, dtype=float)
    if f.shape != (5,) or not np.all(np.isfinite(f)) or np.any(f < 0) or np.any(f > 1):
        raise InvalidFieldError("flexion", flexion, "five finite values in [0, 1] (thumb, index, middle, ring, pinky)")
    hand = _human_hand()
    open_q, power = _poses()["open"], _poses()["power"]
    q = open_q.copy()
    for finger, value in zip(_FINGER_ORDER, f, strict=True):
        cols = [i for i, n in enumerate(hand.joint_names) if n.startswith(finger + "_")]
        q[cols] = (1 - value) * open_q[cols] + value * power[cols]
    return q


class SyntheticHand(HandEstimator):
    """A simulated operator's hand with a vision tracker's errors.

    Args:
        side: ``right`` or ``left`` (a left hand is the right model mirrored, y -> -y in the wrist frame).
        noise: the vision error models (none by default).
        seed: random seed of the noise.
        fps: frame rate of :meth:`frames` / :meth:`motion` timestamps.

    """

    def __init__(self, side: str = "right", noise: VisionNoise | None = None, seed: int = 0, fps: float = 30.0):
        if side not in SIDES:
            raise UnknownChoiceError("hand side", side, SIDES)
        if not (np.isfinite(fps) and fps > 0):
            raise InvalidFieldError("fps", fps, "a positive frame rate [Hz]")
        self.side = side
        self.noise = noise or VisionNoise()
        self.fps = float(fps)
        self.rng = np.random.default_rng(seed)
        self.model = _human_hand()
        self._frames_kp = list(self.model.config.keypoints)
        self._order = np.array([self.model.config.keypoints[f] for f in self._frames_kp])
        self._lag: deque[HandKeypoints] = deque()
        self._script: list[tuple[np.ndarray, np.ndarray]] = []

    # ------------------------------------------------------------------------------------------ noiseless
    def clean_keypoints(
        self, q: np.ndarray, T_camera_wrist: np.ndarray | None = None, timestamp: float = 0.0
    ) -> HandKeypoints:
        """Exact keypoints of ``human_hand`` joints ``q``, in the camera frame (wrist frame if no pose given)."""
        local = np.zeros((21, 3))
        local[self._order] = self.model.frame_positions(q, self._frames_kp)
        if self.side == "left":
            local[:, 1] *= -1.0
        if T_camera_wrist is None:
            return HandKeypoints(local, frame="wrist", side=self.side, timestamp=timestamp)  # type: ignore[arg-type]
        T = np.asarray(T_camera_wrist, dtype=float)
        pts = local @ T[:3, :3].T + T[:3, 3]
        return HandKeypoints(pts, frame="camera", side=self.side, timestamp=timestamp)  # type: ignore[arg-type]

    # ------------------------------------------------------------------------------------------ noisy
    def observe(
        self, q: np.ndarray, T_camera_wrist: np.ndarray | None = None, timestamp: float = 0.0
    ) -> HandKeypoints | None:
        """Keypoints as the simulated tracker reports them (with noise, lag), or ``None`` on a dropout."""
        kp = self.clean_keypoints(q, T_camera_wrist, timestamp)
        n = self.noise
        pts = kp.positions.copy()
        if n.jitter_m > 0:
            pts = pts + self.rng.normal(0.0, n.jitter_m, pts.shape)
        if n.finger_jitter_m > 0:
            pts[list(FINGER_ONLY)] += self.rng.normal(0.0, n.finger_jitter_m, (len(FINGER_ONLY), 3))
        if any(n.rigid_rot_rad):
            from scipy.spatial.transform import Rotation

            R = np.eye(3) if T_camera_wrist is None else np.asarray(T_camera_wrist, dtype=float)[:3, :3]
            dR = R @ Rotation.from_rotvec(self.rng.normal(0.0, 1.0, 3) * n.rigid_rot_rad).as_matrix() @ R.T
            w = kp.positions[0]
            pts = w + (pts - w) @ dR.T
        if any(n.rigid_pos_m):
            pts = pts + self.rng.normal(0.0, 1.0, 3) * n.rigid_pos_m
        if n.depth_bias_m != 0:
            pts[:, 2] += n.depth_bias_m
        noisy = HandKeypoints(pts, frame=kp.frame, side=kp.side, timestamp=timestamp, info={"synthetic": True})
        self._lag.append(noisy)
        delivered = self._lag.popleft() if len(self._lag) > n.lag_frames else self._lag[0]
        if n.dropout_prob > 0 and self.rng.random() < n.dropout_prob:
            return None
        return delivered

    def script(self, qs: Iterable[np.ndarray], T_camera_wrists: Iterable[np.ndarray] | None = None) -> SyntheticHand:
        """Set the motion that :meth:`frames` plays (joint vectors and, optionally, wrist poses)."""
        qs = [np.asarray(q, dtype=float) for q in qs]
        poses = [np.eye(4)] * len(qs) if T_camera_wrists is None else [np.asarray(T) for T in T_camera_wrists]
        if len(poses) != len(qs):
            raise InvalidFieldError("T_camera_wrists", len(poses), f"one pose per joint vector ({len(qs)})")
        self._script = list(zip(qs, poses, strict=True))
        return self

    def frames(self) -> Iterator[HandFrame]:
        """Play the scripted motion (see :meth:`script`) as a tracker would."""
        for i, (q, T) in enumerate(self._script):
            t = i / self.fps
            yield HandFrame(i, t, self.observe(q, T, t))


def pose_motion(names: Sequence[str], frames_per_segment: int = 10) -> list[np.ndarray]:
    """Joint vectors that move through the named poses (e.g. open -> pinch -> power), linearly interpolated."""
    if len(names) < 1 or frames_per_segment < 1:
        raise InvalidFieldError("names", names, "at least one pose name and frames_per_segment >= 1")
    qs = [pose_q(names[0])]
    for a, b in itertools.pairwise(names):
        qa, qb = pose_q(a), pose_q(b)
        qs += [(1 - t) * qa + t * qb for t in np.linspace(0, 1, frames_per_segment + 1)[1:]]
    return qs


def wrist_pose(position: Sequence[float], rotvec: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """A 4x4 pose from a position [m] and an axis-angle rotation vector [rad]."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.asarray(rotvec, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(position, dtype=float)
    return T
