"""The fast retargeting solver: batched kinematics against pinocchio, Jacobians, LM convergence and stopping."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dexshare.errors import HandednessError, InvalidFieldError, InvalidKeypointsError, UnknownChoiceError
from dexshare.hand import HandKeypoints
from dexshare.retarget import RetargetConfig, SolverConfig, load_retargeter
from dexshare.retarget.chains import FrameKinematics
from dexshare.retarget.solver import LevenbergMarquardtSolver
from dexshare.robot import list_robots, load_robot

ROBOTS = list_robots()


def _frames(robot):
    names = [robot.config.wrist_frame, *robot.config.fingertips.values(), *robot.config.keypoints]
    return list(dict.fromkeys(names))


def _pin_jacobians(robot, q, frames):
    """Positions (K, 3) and q-Jacobians (K, 3, nq) from pinocchio (mimic columns folded into their leaders)."""
    model, data = robot.model, robot.data
    M = np.zeros((model.nv, robot.nq))
    for k, name in enumerate(robot.joint_names):
        M[model.idx_vs[model.getJointId(name)], k] = 1.0
    for m in robot.mimics:
        M[model.idx_vs[model.getJointId(m.joint)], robot.joint_names.index(m.leader)] += m.multiplier
    pin.computeJointJacobians(model, data, robot.full_q(q))
    pin.updateFramePlacements(model, data)
    P, J = [], []
    for f in frames:
        fid = robot._frame_ids[f]
        P.append(np.array(data.oMf[fid].translation))
        J.append(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3] @ M)
    return np.array(P), np.array(J)


@pytest.mark.parametrize("name", ROBOTS)
def test_batched_kinematics_match_pinocchio(name):
    robot = load_robot(name)
    frames = _frames(robot)
    kin = FrameKinematics(robot, frames)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = robot.random_q(rng)
        P_ref, J_ref = _pin_jacobians(robot, q, frames)
        P, Jt = kin.jacobians(q)
        np.testing.assert_allclose(P, P_ref, atol=1e-9, rtol=0)
        np.testing.assert_allclose(Jt.transpose(2, 1, 0), J_ref, atol=1e-9, rtol=0)
        np.testing.assert_allclose(kin.positions(q + 0.0), P_ref, atol=1e-9, rtol=0)


@pytest.mark.parametrize("name", ["allegro_right", "human_hand", "panda_arm"])
def test_jacobians_match_finite_differences(name):
    robot = load_robot(name)
    kin = FrameKinematics(robot, _frames(robot))
    q = robot.random_q(np.random.default_rng(4))
    _, Jt = kin.jacobians(q)
    eps = 1e-6
    for i in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[i] = eps
        fd = (kin.positions(q + dq) - kin.positions(q - dq)) / (2 * eps)
        np.testing.assert_allclose(Jt[i].T, fd, atol=1e-8)


def test_cached_forward_pass_follows_q():
    robot = load_robot("allegro_right")
    kin = FrameKinematics(robot, list(robot.config.fingertips.values()))
    rng = np.random.default_rng(5)
    q1, q2 = robot.random_q(rng), robot.random_q(rng)
    p1 = kin.positions(q1).copy()
    q1_copy = q1.copy()
    p2 = kin.positions(q2)
    assert not np.allclose(p1, p2)
    np.testing.assert_array_equal(kin.positions(q1_copy), p1)
    q2[0] += 0.1  # in-place change of the caller's array is seen
    assert not np.allclose(kin.positions(q2), p2)


def test_groups_follow_the_coupling():
    vec = load_retargeter("allegro_right", "vector").solver
    assert vec._n_groups == 4
    assert sorted(np.bincount(vec._joint_group).tolist()) == [4, 4, 4, 4]
    assert load_retargeter("human_hand", "vector").solver._n_groups == 5
    assert load_retargeter("allegro_right", "dexpilot").solver._n_groups == 1
    assert load_retargeter("allegro_right", self_collision=True).solver._n_groups == 1


@pytest.mark.parametrize("robot", ["allegro_right", "human_hand"])
@pytest.mark.parametrize("smooth", [0.0, SolverConfig().smooth_weight])
def test_reachable_targets_converge_in_few_iterations(robot, smooth):
    """Warm start 0.05 rad from an exact solution: a few LM iterations (without smoothness: to ~sqrt(atol) = 10 um)."""
    rt = load_retargeter(robot, "vector", solver_config=SolverConfig(smooth_weight=smooth))
    solver = rt.solver
    rng = np.random.default_rng(6)
    for _ in range(10):
        q_true = rt.robot.random_q(rng)
        targets = solver.vectors(q_true)
        q0 = np.clip(q_true + rng.normal(0, 0.05, rt.robot.nq), rt.robot.lower, rt.robot.upper)
        q, stats = solver.solve(targets, q0, q0)
        assert stats.converged and stats.iterations <= 6, stats
        assert rt.robot.within_limits(q, tol=0.0)
        assert np.abs(solver.vectors(q) - targets).max() < (3e-5 if smooth == 0 else 5e-4)


def test_cost_never_increases_and_early_stop_is_near_optimal(human_keypoints_file):
    """On the recorded stream: no solve ends above its warm start's cost; the per-finger early stop (rtol = 0.1 %
    of the finger's cost) tracks as well as solving every frame to convergence, in a fraction of the iterations."""
    data = np.load(human_keypoints_file)[::2]
    fast = load_retargeter("allegro_right", "vector")
    converge = SolverConfig(rtol=1e-8, atol=0, tol=0, max_iters=200)
    tight = load_retargeter("allegro_right", "vector", solver_config=converge)
    w = fast.terms.weights
    costs, iterations = {"fast": [], "tight": []}, {"fast": [], "tight": []}
    for k in data:
        targets = fast.targets(fast._prepare(k))
        start = float(np.sum((w[:, None] * (fast.solver.vectors(fast.q) - targets)) ** 2))
        for name, rt in (("fast", fast), ("tight", tight)):
            res = rt.retarget(k)
            costs[name].append(res.info["cost"])
            iterations[name].append(res.info["iterations"])
        assert costs["fast"][-1] <= start + 1e-15
    # The first frame has no previous answer: it is solved from several starts (RetargetConfig.fresh_starts), and
    # its iterations add up over them; the warm-started stream is what the early stop is about.
    assert np.mean(iterations["fast"][1:]) < 6 < np.mean(iterations["tight"][1:]), iterations
    assert np.mean(costs["fast"]) < 1.03 * np.mean(costs["tight"]), (np.mean(costs["fast"]), np.mean(costs["tight"]))


def test_solver_config_rejects_bad_values():
    with pytest.raises(InvalidFieldError, match="rtol"):
        SolverConfig(rtol=-1.0)
    with pytest.raises(InvalidFieldError, match="mu_up"):
        SolverConfig(mu_up=0.5)
    with pytest.raises(InvalidFieldError, match="mu_down"):
        SolverConfig(mu_down=1.0)
    with pytest.raises(InvalidFieldError, match="max_iters"):
        SolverConfig(max_iters=0)
    with pytest.raises(InvalidFieldError, match="damping"):
        SolverConfig(damping=0.0)


@pytest.mark.parametrize(
    ("robot", "method"), [("allegro_right", "vector"), ("human_hand", "position"), ("allegro_left", "dexpilot")]
)
def test_numba_kernel_matches_numpy_path(robot, method, human_keypoints_file):
    """The compiled loop and the numpy path are one algorithm: from the same state (warm start, damping), the
    same joints to round-off and the same iterations, frame after frame of the recorded stream."""
    data = np.load(human_keypoints_file)[:120]
    fast = load_retargeter(robot, method, mirror=True, solver_config=SolverConfig(backend="numba"))
    ref = load_retargeter(robot, method, mirror=True, solver_config=SolverConfig(backend="numpy"))
    assert (fast.solver.backend, ref.solver.backend) == ("numba", "numpy")
    for k in (HandKeypoints(k, side="right") for k in data):  # right-hand data: mirrored for allegro_left
        ref.q, ref.solver._mu = fast.q.copy(), fast.solver._mu.copy()
        ref.pinching[:] = fast.pinching
        a, b = fast.retarget(k), ref.retarget(k)
        np.testing.assert_allclose(a.q, b.q, atol=1e-9, rtol=0)
        assert a.info["iterations"] == b.info["iterations"]
        assert a.info["cost"] == pytest.approx(b.info["cost"], rel=1e-9, abs=1e-15)
        # The compiled solve's errors at its answer against numpy's recomputed ones (planted defect it catches:
        # the kernel's errors weighted, or taken at the last iterate instead of the answer).
        np.testing.assert_allclose(a.error, b.error, atol=1e-12, rtol=0)


def test_errors_and_targets_of_a_frame(human_keypoints_file):
    """``solver.errors`` at the last solve's answer and targets are the distances recomputed from FK; at other
    targets or joints they are recomputed, not read from the last solve (planted defect it catches: the cache keyed
    on q alone). ``targets`` is ``s R (h_plus - h_minus)`` exactly (planted: a sign or index slip in its matrix)."""
    from dexshare.retarget.solver import Solver

    rt = load_retargeter("allegro_right", "dexpilot")  # vector terms and fingertip-to-fingertip terms
    solver = rt.solver
    assert solver.backend == "numba"
    kps = np.load(human_keypoints_file)[:20]
    for k in kps:
        kp = rt._prepare(k)
        h = kp.positions
        minus = np.where((rt._minus >= 0)[:, None], h[np.maximum(rt._minus, 0)], 0.0)
        np.testing.assert_array_equal(rt.targets(kp), (h[rt._plus] - minus) @ (rt.scaling * rt.R.T))
        res = rt.retarget(k)
        targets, _ = rt.objective.adjust(kp, rt.targets(kp), rt.terms.weights, {})
        recomputed = Solver.errors(solver, res.q, targets)
        np.testing.assert_allclose(solver.errors(res.q, targets), recomputed, atol=1e-12, rtol=0)
    other = targets + 0.01
    np.testing.assert_allclose(solver.errors(res.q, other), Solver.errors(solver, res.q, other), atol=1e-12)
    q2 = rt.robot.neutral()
    np.testing.assert_allclose(solver.errors(q2, targets), Solver.errors(solver, q2, targets), atol=1e-12)


def test_backend_choice():
    assert load_retargeter("allegro_right").solver.backend == "numba"
    assert load_retargeter("allegro_right", self_collision=True).solver.backend == "numpy"  # collision rows
    with pytest.raises(UnknownChoiceError, match="numpy"):
        load_retargeter("allegro_right", self_collision=True, solver_config=SolverConfig(backend="numba"))
    with pytest.raises(UnknownChoiceError, match="numba"):
        SolverConfig(backend="cuda")


_BACKEND_RT: dict = {}


@settings(max_examples=25, deadline=None)
@given(
    backend=st.sampled_from(["numba", "numpy"]),
    robot=st.sampled_from(["human_hand", "allegro_left"]),
    scale=st.sampled_from([0.0, 1e-6, 0.1, 10.0]),
    noise=arrays(np.float64, (21, 3), elements=st.floats(-1.0, 1.0)),
)
def test_any_finite_keypoints_give_joints_within_limits_or_a_named_error(backend, robot, scale, noise):
    key = (backend, robot)
    if key not in _BACKEND_RT:
        _BACKEND_RT[key] = load_retargeter(robot, "vector", mirror=True, solver_config=SolverConfig(backend=backend))
    rt = _BACKEND_RT[key]
    try:
        res = rt.retarget(noise * scale)
    except (InvalidKeypointsError, HandednessError):  # degenerate, or no hand of the robot's side in metres
        return
    assert scale >= 0.1  # all within 1 mm of the wrist (scale 0 or 1e-6) is degenerate: never retargeted
    assert np.all(np.isfinite(res.q)) and rt.robot.within_limits(res.q, tol=0.0)
    assert np.all(np.isfinite(res.error))


def test_bench_retarget_command(tmp_path, human_keypoints_file, monkeypatch):
    import json

    from click.testing import CliRunner

    from dexshare.cli import bench_retarget as module
    from dexshare.cli.bench_retarget import bench_retarget

    # The command limits the whole process to one thread; keep that out of the rest of the test session.
    monkeypatch.setattr(module, "one_core", lambda: None)

    path = tmp_path / "kp.npy"
    np.save(path, np.load(human_keypoints_file)[:30])
    args = ["--keypoints", str(path), "--roundtrip-samples", "3", "--hold", "3", "--json"]
    out = CliRunner().invoke(bench_retarget, [*args, "--solvers", "lm,lm-numpy"])
    assert out.exit_code == 0, out.output
    row = json.loads(out.output)
    assert row["frames"] == 30 and row["backend"] == "numba"
    lm, ref = row["solvers"]["lm"], row["solvers"]["lm-numpy"]
    assert lm["joint_limit_violations"] == ref["joint_limit_violations"] == 0
    assert lm["mean_iterations"] == ref["mean_iterations"] and lm["roundtrip_mean_mm"] < 0.5
    assert all(lm[f"{stage}_median_ms"] > 0 for stage in ("prepare", "targets", "solver"))  # the per-stage split
    bad = CliRunner().invoke(bench_retarget, [*args, "--solvers", "lm,fast"])
    assert bad.exit_code != 0 and "lm-numpy" in bad.output and "placo" in bad.output
    old = CliRunner().invoke(bench_retarget, [*args, "--solvers", "gn"])  # the deprecated name still runs
    assert old.exit_code == 0 and set(json.loads(old.output)["solvers"]) == {"gn"}, old.output
    arm = CliRunner().invoke(bench_retarget, [*args, "--robot", "panda_arm"])  # a named error, not a traceback
    assert arm.exit_code != 0 and "not arm" in arm.output and "allegro_right" in arm.output, arm.output


def test_gn_is_a_deprecated_alias_of_lm(human_keypoints_file):
    """Configs written with the old name ``gn`` still load, as the ``lm`` solver, with a DeprecationWarning."""
    with pytest.warns(DeprecationWarning, match="'lm'"):
        config = RetargetConfig(solver="gn")
    assert config.solver == "lm" and config == RetargetConfig(solver="lm")
    with pytest.warns(DeprecationWarning):
        old = load_retargeter("allegro_right", solver="gn")
    new = load_retargeter("allegro_right", solver="lm")
    assert isinstance(old.solver, LevenbergMarquardtSolver)
    for k in np.load(human_keypoints_file)[:5]:
        a, b = old.retarget(k), new.retarget(k)
        assert np.array_equal(a.q, b.q) and a.info == b.info and a.info["solver"] == "lm"


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_reset_makes_runs_repeatable(backend, human_keypoints_file):
    """Everything a solve carries to the next frame (warm start, damping) restarts at reset()."""
    data = np.load(human_keypoints_file)[:40]
    rt = load_retargeter("allegro_right", "dexpilot", solver_config=SolverConfig(backend=backend))
    runs = []
    for _ in range(2):
        rt.reset()
        runs.append(np.stack([rt.retarget(k).q for k in data]))
    np.testing.assert_array_equal(runs[0], runs[1])
