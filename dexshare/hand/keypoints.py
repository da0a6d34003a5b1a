"""``HandKeypoints``: 21 MediaPipe landmarks [m] with their frame, side, confidence and time.

Canonical wrist frame (README "Conventions"), fitted from the wrist (0), index MCP (5) and middle MCP (9):

- origin at the wrist;
- +z from the wrist to the middle MCP;
- +x the palm normal pointing out of the palm (the side the fingers curl to), so that the index MCP lies in
  the y-z plane; for a right hand ``x ∝ (index_mcp - wrist) × (middle_mcp - wrist)`` (made orthogonal to z),
  for a left hand the opposite sign (the frame stays a proper rotation);
- +y = z × x: radial (towards the thumb) for a right hand, ulnar for a left hand (its thumb lies on -y).

Mirroring a hand in that frame flips y; mirroring it in a camera/world frame flips x (a horizontal image
flip). Either turns a left hand into a right one, so that a right robot can follow a left operator.

Degenerate inputs (all points at the wrist, collinear wrist/MCPs) still give a proper rotation: the fit
falls back to the camera axes and says so in ``info["degenerate_frame"]``.

:func:`check_hand_geometry` tells keypoints that are not a usable hand from those that are, before they are
retargeted: degenerate points (:class:`DegenerateKeypointsError`), a hand size outside :data:`HAND_SIZE_RANGE_M`
(keypoints not in metres: :class:`KeypointScaleError`), and a label contradicted by the geometry
(:class:`GeometricHandednessError`). Handedness is chirality: fitted as its labelled side, a hand's palm
normal (+x, the side of the thumb's opposition) is the side the fingertips bend to; fitted as the other side,
they bend out of the palm. A flat hand carries no chirality and is accepted.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from dexshare.errors import (
    DegenerateKeypointsError,
    GeometricHandednessError,
    InvalidKeypointsError,
    KeypointScaleError,
    UnknownChoiceError,
)

FRAMES = ("camera", "world", "wrist")
SIDES = ("left", "right")
NUM_KEYPOINTS = 21
#: Keypoint index of each finger's base (thumb CMC, finger MCPs) and of its joints up to the tip.
FINGER_KEYPOINTS: dict[str, tuple[int, ...]] = {
    "thumb": (1, 2, 3, 4),
    "index": (5, 6, 7, 8),
    "middle": (9, 10, 11, 12),
    "ring": (13, 14, 15, 16),
    "pinky": (17, 18, 19, 20),
}
#: Finger of every keypoint index (the wrist, 0, belongs to none).
KEYPOINT_FINGER: dict[int, str] = {i: f for f, idx in FINGER_KEYPOINTS.items() for i in idx}
_EPS = 1e-9
#: The confidence of keypoints given without one: 1 everywhere, read-only and shared (valid by construction).
_FULL_CONFIDENCE = np.ones(NUM_KEYPOINTS)
_FULL_CONFIDENCE.setflags(write=False)
_IDENTITY = np.eye(4)
_IDENTITY.setflags(write=False)
#: Plausible distance [m] from the wrist (0) to the middle-finger MCP (9) of a human hand in metres (an adult's
#: is about 0.09 m); keypoints outside it are in other units or not a hand.
HAND_SIZE_RANGE_M = (0.03, 0.3)
#: Mean bend [m] of the fingertips out of the palm beyond which keypoints are the other side's hand (large
#: enough that tracking noise on an open, flat hand, which has no chirality, does not reach it).
HANDEDNESS_MARGIN_M = 0.02
#: Largest distance from the wrist [m] under which keypoints are taken as collapsed to one point.
DEGENERATE_SPREAD_M = 1e-3
_TIPS = np.array([8, 12, 16, 20])
_MCPS = np.array([5, 9, 13, 17])


def check_keypoints(positions: Any, *, what: str = "keypoints") -> np.ndarray:
    """Return ``positions`` as a float (21, 3) array; raise :class:`InvalidKeypointsError` on NaN/inf/shape."""
    try:
        arr = np.asarray(positions, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidKeypointsError(f"{what}: not a numeric array ({exc}); expected shape (21, 3) [m]") from None
    if arr.shape != (NUM_KEYPOINTS, 3):
        raise InvalidKeypointsError(f"{what}: expected shape (21, 3) [m] in MediaPipe order, got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(arr))[:, 0]})
        raise InvalidKeypointsError(f"{what}: non-finite values (NaN or inf) at keypoints {bad}; all must be finite")
    return arr


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for two 3-vectors (``np.cross`` costs ~20x more on this size: it is called every frame)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def fit_wrist_frame(positions: np.ndarray, side: str = "right") -> tuple[np.ndarray, bool]:
    """The canonical wrist frame ``T_frame_wrist`` (4x4) of keypoints given in some frame, and a degenerate flag.

    Args:
        positions: (21, 3) keypoints [m] (checked).
        side: ``right`` or ``left`` (decides the sign of the palm normal, see the module docstring).

    Returns:
        ``(T, degenerate)``: T's columns are the x, y, z axes and the wrist position; ``degenerate`` is True
        when an axis could not be fitted from the points and a fallback axis was used.

    """
    if side not in SIDES:
        raise UnknownChoiceError("hand side", side, SIDES)
    p = check_keypoints(positions)
    wrist, index, middle = p[0], p[5], p[9]
    degenerate = False
    z = middle - wrist
    nz = float(np.linalg.norm(z))
    if nz < 1e-6:
        z, degenerate = np.array([0.0, 0.0, 1.0]), True
    else:
        z = z / nz
    n = _cross(index - wrist, middle - wrist)
    if side == "left":
        n = -n
    x = n - z * float(n @ z)
    nx = float(np.linalg.norm(x))
    if nx < 1e-9 * max(1.0, nz * nz):
        degenerate = True
        # Any unit vector orthogonal to z: the camera axis least aligned with it.
        axis = np.eye(3)[int(np.argmin(np.abs(z)))]
        x = axis - z * float(axis @ z)
        nx = float(np.linalg.norm(x))
    x = x / nx
    y = _cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, wrist
    return T, degenerate


def palm_curl(positions: np.ndarray, side: str) -> float:
    """Mean bend [m] of the four fingertips (from their MCPs) along the palm normal fitted as a ``side`` hand.

    Positive: the fingers bend into the palm (the geometry agrees with ``side``); negative: out of it (the
    other side's hand); about 0: a flat hand.
    """
    p = check_keypoints(positions)
    T, _ = fit_wrist_frame(p, side)
    return _curl(p, T)


def _curl(p: np.ndarray, T: np.ndarray) -> float:
    return float(np.mean((p[_TIPS] - p[_MCPS]) @ T[:3, 0]))


def _spread(p: np.ndarray) -> float:
    d = p - p[0]
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", d, d))))


def degenerate_keypoints(positions: np.ndarray) -> bool:
    """Whether (21, 3) keypoints [m] are not a hand's (no wrist frame can be fitted to them).

    True when all lie within :data:`DEGENERATE_SPREAD_M` of the wrist (e.g. all zeros), or when the wrist,
    index MCP and middle MCP coincide or are collinear.
    """
    p = check_keypoints(positions)
    return _spread(p) < DEGENERATE_SPREAD_M or fit_wrist_frame(p, "right")[1]


def _hand_geometry(positions: np.ndarray, side: str) -> tuple[float, float, bool]:
    """(size, curl [m], degenerate) of checked (21, 3) keypoints.

    As the wrist to middle-MCP distance, :func:`palm_curl` and :func:`fit_wrist_frame`'s flag compute them, on
    Python floats: it runs on every retargeted frame, where numpy's per-call overhead would dominate.
    """
    p = positions.tolist()
    w0, w1, w2 = p[0]
    i0, i1, i2 = p[5][0] - w0, p[5][1] - w1, p[5][2] - w2
    z0, z1, z2 = p[9][0] - w0, p[9][1] - w1, p[9][2] - w2
    nz = math.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    if nz < 1e-6:
        return nz, 0.0, True
    sign = -1.0 if side == "left" else 1.0
    n0, n1, n2 = (sign * (i1 * z2 - i2 * z1), sign * (i2 * z0 - i0 * z2), sign * (i0 * z1 - i1 * z0))
    u0, u1, u2 = z0 / nz, z1 / nz, z2 / nz
    d = n0 * u0 + n1 * u1 + n2 * u2
    x0, x1, x2 = n0 - u0 * d, n1 - u1 * d, n2 - u2 * d
    nx = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if nx < 1e-9 * max(1.0, nz * nz):
        return nz, 0.0, True
    curl = 0.0
    for tip, mcp in ((8, 5), (12, 9), (16, 13), (20, 17)):
        t, m = p[tip], p[mcp]
        curl += (t[0] - m[0]) * x0 + (t[1] - m[1]) * x1 + (t[2] - m[2]) * x2
    return nz, curl / (4.0 * nx), False


def check_hand_geometry(keypoints: HandKeypoints, *, what: str = "keypoints") -> HandKeypoints:
    """``keypoints`` if they are a usable hand of their labelled side, in metres (see the module docstring).

    Raises:
        DegenerateKeypointsError: every point within :data:`DEGENERATE_SPREAD_M` of the wrist, or the wrist,
            index MCP and middle MCP collinear (no wrist frame can be fitted).
        KeypointScaleError: the wrist to middle-MCP distance is outside :data:`HAND_SIZE_RANGE_M`.
        GeometricHandednessError: the fingertips bend more than :data:`HANDEDNESS_MARGIN_M` out of the palm
            fitted as ``keypoints.side``: a hand of the other side.

    """
    size, curl, degenerate = _hand_geometry(keypoints.positions, keypoints.side)
    # the spread is at least the wrist to middle-MCP distance, so it is measured only where that is short
    spread = _spread(keypoints.positions) if degenerate or size < DEGENERATE_SPREAD_M else size
    if spread < DEGENERATE_SPREAD_M or degenerate:
        raise DegenerateKeypointsError(
            f"{what}: degenerate keypoints (largest distance from the wrist {spread:.3g} m; wrist, index MCP and "
            "middle MCP must not coincide or be collinear); valid: the 21 landmarks of a hand [m]"
        )
    lo, hi = HAND_SIZE_RANGE_M
    if not lo <= size <= hi:
        hint = " (millimetres? divide by 1000)" if size > hi * 10 else ""
        raise KeypointScaleError(
            f"{what}: hand size (wrist to middle-finger MCP) is {size:.4g} m{hint}; valid: {lo:g} .. {hi:g} m "
            "(keypoints in metres)"
        )
    if curl < -HANDEDNESS_MARGIN_M:
        other = "left" if keypoints.side == "right" else "right"
        raise GeometricHandednessError(keypoints.side, other, curl)
    return keypoints


@dataclass(frozen=True)
class HandKeypoints:
    """One hand: 21 MediaPipe keypoints [m] in a named frame.

    Attributes:
        positions: (21, 3) [m], MediaPipe order (``dexshare.robot.KEYPOINT_NAMES``).
        frame: ``camera`` (camera frame of the estimator: x right, y down, z forward), ``world`` (any fixed
            world frame) or ``wrist`` (the canonical wrist frame, see the module docstring).
        side: ``right`` or ``left``: the operator's real hand.
        confidence: (21,) per-point confidence or visibility in [0, 1] (1 where the source has none: then a
            shared read-only array).
        timestamp: [s].
        T_ref_wrist: (4, 4) pose of the canonical wrist frame in the frame the keypoints came from (set by
            :meth:`to_wrist`; identity for keypoints that started in the wrist frame).
        ref_frame: the frame ``T_ref_wrist`` is expressed in.
        info: free-form facts about how the keypoints were made (estimator score, flags such as
            ``degenerate_frame`` or ``mirrored``).

    """

    positions: np.ndarray
    frame: Literal["camera", "world", "wrist"] = "wrist"
    side: Literal["left", "right"] = "right"
    confidence: np.ndarray | None = None
    timestamp: float = 0.0
    T_ref_wrist: np.ndarray = field(default_factory=_IDENTITY.copy)
    ref_frame: str = "wrist"
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "positions", check_keypoints(self.positions))
        if self.frame not in FRAMES:
            raise UnknownChoiceError("keypoint frame", self.frame, FRAMES)
        if self.side not in SIDES:
            raise UnknownChoiceError("hand side", self.side, SIDES)
        # Validation runs on every retargeted frame: ndarray methods (``.all()``) and ``math`` on scalars, which
        # skip numpy's Python-level wrappers; the default confidence is a shared constant, valid as it is.
        if self.confidence is None:
            object.__setattr__(self, "confidence", _FULL_CONFIDENCE)
        else:
            conf = np.asarray(self.confidence, dtype=float)
            if conf.shape != (NUM_KEYPOINTS,) or not np.isfinite(conf).all():
                raise InvalidKeypointsError(f"confidence: expected 21 finite values in [0, 1], got shape {conf.shape}")
            object.__setattr__(self, "confidence", conf)
        T = np.asarray(self.T_ref_wrist, dtype=float)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise InvalidKeypointsError(f"T_ref_wrist: expected a finite 4x4 pose, got shape {T.shape}")
        object.__setattr__(self, "T_ref_wrist", T)
        if not math.isfinite(self.timestamp):
            raise InvalidKeypointsError(f"timestamp: expected a finite time [s], got {self.timestamp}")
        self.positions.setflags(write=False)

    # ---------------------------------------------------------------------------------------- conversions
    def to_wrist(self) -> HandKeypoints:
        """The same hand in its canonical wrist frame; ``T_ref_wrist`` keeps the fitted wrist pose."""
        if self.frame == "wrist":
            return self
        T, degenerate = fit_wrist_frame(self.positions, self.side)
        local = (self.positions - T[:3, 3]) @ T[:3, :3]
        info = {**self.info, "degenerate_frame": degenerate}
        return dataclasses.replace(self, positions=local, frame="wrist", T_ref_wrist=T, ref_frame=self.frame, info=info)

    def mirrored(self) -> HandKeypoints:
        """The mirror image (a left hand becomes a right hand): y flips in the wrist frame, x in other frames."""
        axis = 1 if self.frame == "wrist" else 0
        flip = np.ones(3)
        flip[axis] = -1.0
        side: Literal["left", "right"] = "right" if self.side == "left" else "left"
        info = {**self.info, "mirrored": not self.info.get("mirrored", False)}
        # In the wrist frame the reference pose mirrors too: T' = S_x T S_y (S_x flips the reference frame's x,
        # S_y the local y), a proper rotation again, so that wrist motions mirror with the fingers.
        T_ref = self.T_ref_wrist
        if self.frame == "wrist":
            T_ref = np.diag([-1.0, 1.0, 1.0, 1.0]) @ T_ref @ np.diag([1.0, -1.0, 1.0, 1.0])
        return dataclasses.replace(self, positions=self.positions * flip, side=side, T_ref_wrist=T_ref, info=info)

    def as_side(self, side: str) -> HandKeypoints:
        """These keypoints as a ``side`` hand: unchanged if already that side, mirrored otherwise."""
        if side not in SIDES:
            raise UnknownChoiceError("hand side", side, SIDES)
        return self if self.side == side else self.mirrored()

    @property
    def wrist_pose(self) -> np.ndarray:
        """``T_ref_wrist``: pose (4x4) of the canonical wrist frame in :attr:`ref_frame`."""
        return self.T_ref_wrist

    def fingertip_positions(self) -> np.ndarray:
        """The five fingertips (thumb..pinky), shape (5, 3) [m]."""
        return self.positions[[4, 8, 12, 16, 20]]
