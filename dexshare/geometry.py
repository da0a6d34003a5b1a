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

__all__ = ["apply_pose_delta", "apply_pose_delta_pr", "pose_delta", "quat_to_mat", "skew", "so3_exp", "so3_log"]

_SMALL_ANGLE = 1e-8  # [rad]: below, the series of sin(t)/t and (1 - cos t)/t^2 to second order are exact in floats
_NEAR_PI = 1e-2  # sin(theta) [-]: below (with theta > pi/2), the axis comes from the symmetric part of R
_F64 = np.dtype(np.float64)

# The functions work on Python floats (``tolist``) and build one array at the end: on 3-vectors and 3x3 matrices
# that is several times faster than numpy's per-operation overhead.


def _as(value: object, shape: tuple[int, ...], name: str, what: str) -> np.ndarray:
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == shape:
        return value
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise InvalidFieldError(name, arr.shape, f"shape {shape}: {what}")
    return arr


def _exp(x: float, y: float, z: float) -> tuple[float, ...]:
    """The 9 entries (row-major) of exp([r]x), r = (x, y, z)."""
    t2 = x * x + y * y + z * z
    if t2 < _SMALL_ANGLE * _SMALL_ANGLE:
        c, a, b = 1.0 - 0.5 * t2, 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        c, a = math.cos(t), math.sin(t) / t
        b = (1.0 - c) / t2
    bxy, bxz, byz, ax, ay, az = b * x * y, b * x * z, b * y * z, a * x, a * y, a * z
    return (c + b * x * x, bxy - az, bxz + ay, bxy + az, c + b * y * y, byz - ax, bxz - ay, byz + ax, c + b * z * z)


def _log(
    r00: float, r01: float, r02: float, r10: float, r11: float, r12: float, r20: float, r21: float, r22: float
) -> tuple[float, float, float]:
    """The rotation vector of the rotation matrix with these entries (row-major); see :func:`so3_log`."""
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01  # 2 sin(theta) axis
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(s, c)
    if s >= _NEAR_PI or c > 0.0:
        k = 0.5 + s * s / 12.0 if s < _SMALL_ANGLE else 0.5 * theta / s
        return (k * vx, k * vy, k * vz)
    # Near pi: (R + R^T) / 2 - cos(theta) I = (1 - cos(theta)) axis axis^T; take its largest column.
    d0, d1, d2 = r00 - c, r11 - c, r22 - c
    s01, s02, s12 = 0.5 * (r01 + r10), 0.5 * (r02 + r20), 0.5 * (r12 + r21)
    if d0 >= d1 and d0 >= d2:
        u = (d0, s01, s02)
    elif d1 >= d2:
        u = (s01, d1, s12)
    else:
        u = (s02, s12, d2)
    norm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if u[0] * vx + u[1] * vy + u[2] * vz < 0.0:
        norm = -norm
    k = theta / norm
    return (k * u[0], k * u[1], k * u[2])


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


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
    return np.array(_exp(x, y, z)).reshape(3, 3)


def so3_log(R: np.ndarray) -> np.ndarray:
    """The rotation vector ``r`` (3,) [rad], ``|r|`` in [0, pi], with ``exp([r]x) = R`` for a rotation ``R`` (3, 3).

    The angle is ``atan2(sin, cos)`` (well conditioned over [0, pi]); near pi the axis is read from the symmetric
    part of ``R`` and its sign from the antisymmetric part, so ``exp(log(R)) = R`` to round-off there too. At
    exactly pi, ``r`` and ``-r`` are both logarithms; either may be returned.

    Raises:
        InvalidFieldError: ``R`` is not of shape (3, 3).

    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _as(R, (3, 3), "R", "a rotation matrix").tolist()
    return np.array(_log(r00, r01, r02, r10, r11, r12, r20, r21, r22))


def apply_pose_delta(T_a_b: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The pose ``T_a_b`` (4, 4) moved by ``delta = [dp (3) [m], dr (3) [rad]]`` in frame ``a``: a new (4, 4) pose.

    ``p' = p + dp``, ``R' = exp([dr]x) R`` (the module docstring); the last row is kept as given.

    Raises:
        InvalidFieldError: ``T_a_b`` is not (4, 4) or ``delta`` not (6,).

    """
    (a0, a1, a2, px), (b0, b1, b2, py), (c0, c1, c2, pz), last = _as(T_a_b, (4, 4), "T_a_b", "a pose").tolist()
    dx, dy, dz, rx, ry, rz = _as(delta, (6,), "delta", "[dp (3) [m], dr (3) [rad]]").tolist()
    e00, e01, e02, e10, e11, e12, e20, e21, e22 = _exp(rx, ry, rz)
    return np.array(
        (
            *(e00 * a0 + e01 * b0 + e02 * c0, e00 * a1 + e01 * b1 + e02 * c1, e00 * a2 + e01 * b2 + e02 * c2, px + dx),
            *(e10 * a0 + e11 * b0 + e12 * c0, e10 * a1 + e11 * b1 + e12 * c1, e10 * a2 + e11 * b2 + e12 * c2, py + dy),
            *(e20 * a0 + e21 * b0 + e22 * c0, e20 * a1 + e21 * b1 + e22 * c1, e20 * a2 + e21 * b2 + e22 * c2, pz + dz),
            *last,
        )
    ).reshape(4, 4)


def apply_pose_delta_pr(p: np.ndarray, R: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`apply_pose_delta` on a pose given as position ``p`` (3,) [m] and rotation ``R`` (3, 3): ``(p', R')``.

    Raises:
        InvalidFieldError: ``p`` is not (3,), ``R`` not (3, 3) or ``delta`` not (6,).

    """
    T = np.eye(4)
    T[:3, :3] = _as(R, (3, 3), "R", "a rotation matrix")
    T[:3, 3] = _as(p, (3,), "p", "a position [m]")
    moved = apply_pose_delta(T, delta)
    return moved[:3, 3].copy(), moved[:3, :3].copy()


def pose_delta(T_a_b0: np.ndarray, T_a_b1: np.ndarray) -> np.ndarray:
    """The delta ``[dp (3) [m], dr (3) [rad]]`` in frame ``a`` that moves pose ``T_a_b0`` (4, 4) to ``T_a_b1``.

    ``dp = p1 - p0``, ``dr = log(R1 R0^T)``, so that ``apply_pose_delta(T_a_b0, pose_delta(T_a_b0, T_a_b1))``
    is ``T_a_b1`` to round-off.

    Raises:
        InvalidFieldError: a pose is not (4, 4).

    """
    (a0, a1, a2, px), (b0, b1, b2, py), (c0, c1, c2, pz), _ = _as(T_a_b0, (4, 4), "T_a_b0", "a pose").tolist()
    (d0, d1, d2, qx), (e0, e1, e2, qy), (f0, f1, f2, qz), _ = _as(T_a_b1, (4, 4), "T_a_b1", "a pose").tolist()
    # M = R1 R0^T: M[i][j] = row i of R1 . row j of R0.
    m = _log(
        d0 * a0 + d1 * a1 + d2 * a2,
        d0 * b0 + d1 * b1 + d2 * b2,
        d0 * c0 + d1 * c1 + d2 * c2,
        e0 * a0 + e1 * a1 + e2 * a2,
        e0 * b0 + e1 * b1 + e2 * b2,
        e0 * c0 + e1 * c1 + e2 * c2,
        f0 * a0 + f1 * a1 + f2 * a2,
        f0 * b0 + f1 * b1 + f2 * b2,
        f0 * c0 + f1 * c1 + f2 * c2,
    )
    return np.array((qx - px, qy - py, qz - pz, *m))
