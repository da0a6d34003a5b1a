"""dexshare.geometry: group invariants of so3_exp / so3_log, their edge cases, pinocchio agreement, pose deltas."""

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dexshare.errors import DexshareError, InvalidFieldError
from dexshare.geometry import apply_pose_delta, pose_delta, skew, so3_exp, so3_log

AXES = [
    np.array(a, dtype=float) / np.linalg.norm(a)
    for a in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -1, 0], [0, 1, -1], [-1, 0, 1], [1, -2, 3], [-3, 1, 1])
]
vectors = arrays(np.float64, 3, elements=st.floats(-4.0, 4.0))


def _random_rotvecs(n, seed, max_angle=np.pi):
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * rng.uniform(0.0, max_angle, (n, 1))


def _is_rotation(R, tol=1e-12):
    return np.allclose(R @ R.T, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol


@settings(max_examples=200, deadline=None)
@given(vectors)
def test_exp_is_a_rotation_and_log_inverts_it(r):
    R = so3_exp(r)
    assert _is_rotation(R)
    w = so3_log(R)
    assert np.linalg.norm(w) <= np.pi + 1e-12
    np.testing.assert_allclose(so3_exp(w), R, atol=1e-12)
    if np.linalg.norm(r) < np.pi - 1e-6:  # inside the principal range log(exp(r)) is r itself
        np.testing.assert_allclose(w, r, atol=1e-11)


@settings(max_examples=100, deadline=None)
@given(vectors, vectors)
def test_exp_is_a_homomorphism_along_one_axis_and_inverse_is_transpose(r, u):
    np.testing.assert_allclose(so3_exp(0.3 * r) @ so3_exp(0.7 * r), so3_exp(r), atol=1e-12)
    np.testing.assert_allclose(so3_exp(-r), so3_exp(r).T, atol=1e-15)
    np.testing.assert_allclose(skew(r) @ u, np.cross(r, u), atol=1e-12)
    np.testing.assert_allclose(so3_exp(r) @ r, r, atol=1e-12)  # the axis is fixed


def test_small_angles():
    assert np.array_equal(so3_exp(np.zeros(3)), np.eye(3))
    assert np.array_equal(so3_log(np.eye(3)), np.zeros(3))
    for t in (1e-300, 1e-12, 1e-9, 1e-8, 1.0001e-8, 1e-6, 1e-4):
        for a in AXES:
            r = t * a
            R = so3_exp(r)
            np.testing.assert_allclose(R, np.eye(3) + skew(r) + 0.5 * skew(r) @ skew(r), atol=1e-15)
            np.testing.assert_allclose(so3_log(R), r, rtol=1e-9, atol=1e-300)


@pytest.mark.parametrize("eps", [0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3, 9.9e-3, 1.01e-2, 0.1])
def test_near_and_at_pi(eps):
    """Close to pi the antisymmetric part vanishes: the axis is still recovered, with its sign."""
    for a in AXES:
        r = (np.pi - eps) * a
        R = so3_exp(r)
        w = so3_log(R)
        np.testing.assert_allclose(so3_exp(w), R, atol=1e-13)
        assert abs(np.linalg.norm(w) - (np.pi - eps)) < 1e-12
        if eps >= 1e-9:  # away from pi itself the logarithm is unique
            np.testing.assert_allclose(w, r, atol=1e-9)
        else:  # at pi, r and -r are the same rotation
            assert min(np.abs(w - r).max(), np.abs(w + r).max()) < 1e-6


def test_agrees_with_pinocchio():
    for r in _random_rotvecs(2000, 0):
        R = pin.exp3(r)
        np.testing.assert_allclose(so3_exp(r), R, atol=1e-14)
        # pinocchio's log3 takes acos of the trace (accurate to ~1e-12 near 0 and pi; exact formula elsewhere)
        np.testing.assert_allclose(so3_log(R), pin.log3(R), atol=1e-10)
    for r in _random_rotvecs(200, 1, max_angle=1e-3):
        np.testing.assert_allclose(so3_log(pin.exp3(r)), pin.log3(pin.exp3(r)), atol=1e-12)


def test_pose_delta_and_apply_are_inverse():
    rng = np.random.default_rng(2)
    for r0, r1 in zip(_random_rotvecs(200, 3), _random_rotvecs(200, 4), strict=True):
        T0, T1 = np.eye(4), np.eye(4)
        T0[:3, :3], T0[:3, 3] = so3_exp(r0), rng.normal(size=3)
        T1[:3, :3], T1[:3, 3] = so3_exp(r1), rng.normal(size=3)
        d = pose_delta(T0, T1)
        assert d.shape == (6,)
        np.testing.assert_allclose(apply_pose_delta(T0, d), T1, atol=1e-12)
        delta = np.concatenate([rng.normal(size=3), _random_rotvecs(1, int(rng.integers(1 << 30)), 3.0)[0]])
        np.testing.assert_allclose(pose_delta(T0, apply_pose_delta(T0, delta)), delta, atol=1e-11)


def test_apply_pose_delta_frames_and_copy():
    """The delta is applied on the left, in the parent frame: p' = p + dp, R' = exp([dr]x) R; the input is kept."""
    T = np.eye(4)
    T[:3, :3] = so3_exp(np.array([0.0, 0.0, np.pi / 2]))
    T[:3, 3] = [1.0, 2.0, 3.0]
    before = T.copy()
    out = apply_pose_delta(T, [0.1, 0.0, 0.0, np.pi / 2, 0.0, 0.0])
    assert np.array_equal(T, before) and out is not T
    np.testing.assert_allclose(out[:3, 3], [1.1, 2.0, 3.0], atol=1e-15)
    np.testing.assert_allclose(out[:3, :3], so3_exp(np.array([np.pi / 2, 0, 0])) @ before[:3, :3], atol=1e-15)
    np.testing.assert_allclose(out[3], [0, 0, 0, 1])
    np.testing.assert_allclose(pose_delta(T, T), np.zeros(6), atol=0)


def test_bad_shapes_are_named_errors():
    for call, match in (
        (lambda: so3_exp(np.zeros(4)), "r"),
        (lambda: so3_log(np.eye(4)), "R"),
        (lambda: apply_pose_delta(np.eye(4), np.zeros(7)), "delta"),
        (lambda: apply_pose_delta(np.eye(3), np.zeros(6)), "T_a_b"),
        (lambda: pose_delta(np.eye(4), np.eye(3)), "T_a_b1"),
    ):
        with pytest.raises(InvalidFieldError, match=match) as exc:
            call()
        assert isinstance(exc.value, DexshareError) and "shape" in str(exc.value)


def test_imports_numpy_only():
    code = (
        "import sys, dexshare.geometry; "
        "print(sorted(m for m in ('pinocchio', 'scipy', 'torch', 'mujoco', 'meshcat', 'numba') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
