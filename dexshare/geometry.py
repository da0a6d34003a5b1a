"""Rotations and pose deltas on one backend (numpy): ``so3_exp``, ``so3_log``, ``apply_pose_delta``, ``pose_delta``.

Conventions (README "Conventions"):

- a pose is a (4, 4) homogeneous transform ``T_a_b``: frame ``b`` in frame ``a``, translation in [m];
- a rotation vector (axis-angle) ``r`` (3,) [rad] is ``theta * axis``, its norm ``theta`` in [0, pi];
- a pose delta is ``[dp (3) [m], dr (3) [rad]]``, both expressed in the pose's parent frame ``a`` (the world frame,
  for actions), and applied on the left: ``p' = p + dp``, ``R' = exp([dr]x) R``. :func:`pose_delta` is its
  inverse: ``dp = p1 - p0``, ``dr = log(R1 R0^T)``.

The functions take one pose or vector each (no batch dimension) and return new arrays; they import nothing beyond
numpy and the standard library.
"""

from __future__ import annotations

import math

import numpy as np

from dexshare.errors import InvalidFieldError

__all__ = ["apply_pose_delta", "pose_delta", "skew", "so3_exp", "so3_log"]

_SMALL_ANGLE = 1e-8  # [rad]: below, the series of sin(t)/t and (1 - cos t)/t^2 to second order are exact in floats
_NEAR_PI = 1e-2  # sin(theta) [-]: below (with theta > pi/2), the axis comes from the symmetric part of R


def _as(value: object, shape: tuple[int, ...], name: str, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise InvalidFieldError(name, arr.shape, f"shape {shape}: {what}")
    return arr


def skew(v: np.ndarray) -> np.ndarray:
    """The (3, 3) cross-product matrix ``[v]x`` of a (3,) vector: ``[v]x u = v x u``."""
    x, y, z = _as(v, (3,), "v", "a 3-vector").tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def so3_exp(r: np.ndarray) -> np.ndarray:
    """The rotation matrix ``exp([r]x)`` (3, 3) of a rotation vector ``r`` (3,) [rad] (Rodrigues' formula).

    Exact to round-off for every ``r``, ``0`` included (identity); ``|r| > pi`` wraps around as rotations do.

    Raises:
        InvalidFieldError: ``r`` is not of shape (3,).

    """
    x, y, z = _as(r, (3,), "r", "a rotation vector [rad]").tolist()
    t2 = x * x + y * y + z * z
    if t2 < _SMALL_ANGLE * _SMALL_ANGLE:
        c, a, b = 1.0 - 0.5 * t2, 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        c, a = math.cos(t), math.sin(t) / t
        b = (1.0 - c) / t2
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    return np.array(
        [
            [c + b * x * x, bxy - a * z, bxz + a * y],
            [bxy + a * z, c + b * y * y, byz - a * x],
            [bxz - a * y, byz + a * x, c + b * z * z],
        ]
    )


def so3_log(R: np.ndarray) -> np.ndarray:
    """The rotation vector ``r`` (3,) [rad], ``|r|`` in [0, pi], with ``exp([r]x) = R`` for a rotation ``R`` (3, 3).

    The angle is ``atan2(sin, cos)`` (well conditioned over [0, pi]); near pi the axis is read from the symmetric
    part of ``R`` and its sign from the antisymmetric part, so ``exp(log(R)) = R`` to round-off there too. At
    exactly pi, ``r`` and ``-r`` are both logarithms; either may be returned.

    Raises:
        InvalidFieldError: ``R`` is not of shape (3, 3).

    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _as(R, (3, 3), "R", "a rotation matrix").tolist()
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01  # 2 sin(theta) axis
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(s, c)
    if s >= _NEAR_PI or c > 0.0:
        k = 0.5 + s * s / 12.0 if s < _SMALL_ANGLE else 0.5 * theta / s
        return np.array([k * vx, k * vy, k * vz])
    # Near pi: (R + R^T) / 2 - cos(theta) I = (1 - cos(theta)) axis axis^T; take its largest column.
    d0, d1, d2 = r00 - c, r11 - c, r22 - c
    s01, s02, s12 = 0.5 * (r01 + r10), 0.5 * (r02 + r20), 0.5 * (r12 + r21)
    if d0 >= d1 and d0 >= d2:
        col = (d0, s01, s02)
    elif d1 >= d2:
        col = (s01, d1, s12)
    else:
        col = (s02, s12, d2)
    norm = math.sqrt(col[0] * col[0] + col[1] * col[1] + col[2] * col[2])
    if col[0] * vx + col[1] * vy + col[2] * vz < 0.0:
        norm = -norm
    return np.array([theta * col[0] / norm, theta * col[1] / norm, theta * col[2] / norm])


def apply_pose_delta(T_a_b: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The pose ``T_a_b`` (4, 4) moved by ``delta = [dp (3) [m], dr (3) [rad]]`` in frame ``a``: a new (4, 4) pose.

    ``p' = p + dp``, ``R' = exp([dr]x) R`` (the module docstring); the last row is kept as given.

    Raises:
        InvalidFieldError: ``T_a_b`` is not (4, 4) or ``delta`` not (6,).

    """
    T = _as(T_a_b, (4, 4), "T_a_b", "a homogeneous pose").copy()
    d = _as(delta, (6,), "delta", "[dp (3) [m], dr (3) [rad]]")
    T[:3, 3] += d[:3]
    T[:3, :3] = so3_exp(d[3:]) @ T[:3, :3]
    return T


def pose_delta(T_a_b0: np.ndarray, T_a_b1: np.ndarray) -> np.ndarray:
    """The delta ``[dp (3) [m], dr (3) [rad]]`` in frame ``a`` that moves pose ``T_a_b0`` (4, 4) to ``T_a_b1``.

    ``dp = p1 - p0``, ``dr = log(R1 R0^T)``, so that ``apply_pose_delta(T_a_b0, pose_delta(T_a_b0, T_a_b1))``
    is ``T_a_b1`` to round-off.

    Raises:
        InvalidFieldError: a pose is not (4, 4).

    """
    T0 = _as(T_a_b0, (4, 4), "T_a_b0", "a homogeneous pose")
    T1 = _as(T_a_b1, (4, 4), "T_a_b1", "a homogeneous pose")
    out = np.empty(6)
    out[:3] = T1[:3, 3] - T0[:3, 3]
    out[3:] = so3_log(T1[:3, :3] @ T0[:3, :3].T)
    return out
