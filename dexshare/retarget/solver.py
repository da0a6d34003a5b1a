"""Least-squares solvers for keypoint retargeting: a pinocchio Gauss-Newton solver (default) and placo.

Both minimise the same objective over the joint vector ``q`` (in ``RobotModel.joint_names`` order)::

    sum_t || w_t (p_a(q) - p_b(q) - v_t) ||^2  +  smooth_weight || q - q_prev ||^2  +  collision penalties

with the joint limits as hard constraints, where ``p_a`` is a robot frame position in the robot's root frame
and ``p_b`` another frame or a constant point, ``v_t`` the target vector from the human keypoints, and
``q_prev`` the previous frame's answer (the temporal smoothness term is part of the objective, so it trades
off against tracking instead of being a filter applied afterwards).

``GaussNewtonSolver`` (``solver="gn"``): Levenberg-Marquardt-damped Gauss-Newton on pinocchio's analytic
frame Jacobians, warm-started at the previous answer. Joint limits are enforced by an active-set projection
(joints at a bound whose gradient pushes outwards are frozen, the step is solved on the others and the
result projected on the box), so every iterate is inside the limits. A step that raises the cost is
rejected and the damping increased. For a hand the Hessian is block-diagonal per finger, so each Allegro
finger is solved as its own 4-DoF problem in effect; coupling terms (DexPilot's thumb-finger vectors,
collision pairs) fill the off-diagonal blocks.

``PlacoSolver`` (``solver="placo"``): the same tasks as placo position / relative-position tasks, joint limits
as placo hard constraints, the smoothness term as a soft joints task; one QP per iteration.
"""

from __future__ import annotations

import abc
import os
import tempfile
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, UnknownChoiceError

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

SOLVERS = ("gn", "placo")


@dataclass(frozen=True)
class SolverConfig:
    """Options of a retargeting solver.

    Attributes:
        max_iters: Gauss-Newton (or placo QP) iterations per frame at most.
        tol: stop when the largest joint step is below this [rad].
        smooth_weight: weight of ``||q - q_prev||^2`` [m^2/rad^2] (temporal smoothness, part of the objective).
        damping: initial Levenberg-Marquardt damping [m^2/rad^2].
        collision_weight: weight of the finger self-collision penalty (0 turns it off).
        collision_margin: minimum distance [m] kept between the fingertip frames of different fingers.
        max_step: largest joint step [rad] of one Gauss-Newton iteration (a trust region).

    """

    max_iters: int = 30
    tol: float = 1e-3
    smooth_weight: float = 3e-5
    damping: float = 1e-9
    collision_weight: float = 0.0
    collision_margin: float = 0.02
    max_step: float = 0.2

    def __post_init__(self) -> None:
        if not (isinstance(self.max_iters, int) and self.max_iters >= 1):
            raise InvalidFieldError("max_iters", self.max_iters, "an integer >= 1")
        for name in ("tol", "smooth_weight", "damping", "collision_weight", "collision_margin", "max_step"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidFieldError(name, value, "a finite number >= 0")


@dataclass
class Terms:
    """The residual terms of a retargeting problem (see the module docstring).

    Attributes:
        frames: the robot frames whose positions enter the residuals.
        a: (T,) index in ``frames`` of each term's point.
        b: (T,) index in ``frames`` of each term's origin, or -1 for a constant origin ``origin[t]``.
        origin: (T, 3) constant origins [m] (root frame) where ``b == -1``.
        weights: (T,) term weights.
        collision_pairs: pairs of indices in ``frames`` kept ``collision_margin`` apart (if enabled).

    """

    frames: list[str]
    a: np.ndarray
    b: np.ndarray
    origin: np.ndarray
    weights: np.ndarray
    collision_pairs: list[tuple[int, int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.a = np.asarray(self.a, dtype=int)
        self.b = np.asarray(self.b, dtype=int)
        self.origin = np.asarray(self.origin, dtype=float).reshape(-1, 3)
        self.weights = np.asarray(self.weights, dtype=float)

    @property
    def n(self) -> int:
        """Number of vector terms."""
        return int(self.a.shape[0])


@dataclass(frozen=True)
class SolveStats:
    """How a solve went: iterations, final cost, whether it converged (step below ``tol``)."""

    iterations: int
    cost: float
    converged: bool


class Solver(abc.ABC):
    """Minimises the objective of the module docstring for a fixed :class:`Terms` structure."""

    def __init__(self, robot: RobotModel, terms: Terms, config: SolverConfig) -> None:
        self.robot = robot
        self.terms = terms
        self.config = config
        self.lower = robot.lower.copy()
        self.upper = robot.upper.copy()

    @abc.abstractmethod
    def solve(
        self, targets: np.ndarray, q0: np.ndarray, q_prev: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, SolveStats]:
        """Solve from ``q0`` for ``targets`` (T, 3) [m]; ``weights`` (T,) override the terms' weights."""

    @abc.abstractmethod
    def points(self, q: np.ndarray) -> np.ndarray:
        """Positions (len(frames), 3) [m] of the terms' frames at ``q``."""

    def vectors(self, q: np.ndarray) -> np.ndarray:
        """The terms' robot vectors ``p_a - p_b`` (T, 3) [m] at ``q``."""
        P = self.points(q)
        t = self.terms
        base = np.where((t.b >= 0)[:, None], P[np.maximum(t.b, 0)], t.origin)
        return P[t.a] - base


class GaussNewtonSolver(Solver):
    """Damped Gauss-Newton with box constraints on pinocchio's analytic Jacobians (see the module docstring)."""

    def __init__(self, robot: RobotModel, terms: Terms, config: SolverConfig) -> None:
        import pinocchio as pin

        super().__init__(robot, terms, config)
        self._pin = pin
        model = robot.model
        self._fids = [robot._frame_ids[f] for f in terms.frames]
        # Jacobian columns of q (mimic joints add their multiple to their leader's column).
        self._M = np.zeros((model.nv, robot.nq))
        for k, name in enumerate(robot.joint_names):
            self._M[model.idx_vs[model.getJointId(name)], k] = 1.0
        for m in robot.mimics:
            self._M[model.idx_vs[model.getJointId(m.joint)], robot.joint_names.index(m.leader)] += m.multiplier
        self._plain_cols = None
        if not robot.mimics and model.nv == robot.nq:
            self._plain_cols = np.array([model.idx_vs[model.getJointId(n)] for n in robot.joint_names])
        self._pair = np.flatnonzero(terms.b >= 0)
        self._origin = np.where((terms.b < 0)[:, None], terms.origin, 0.0)
        self._diag = np.diag_indices(robot.nq)
        self._mu = 1e-3  # Marquardt damping, carried from frame to frame
        self._rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def _kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin, model, data = self._pin, self.robot.model, self.robot.data
        pin.computeJointJacobians(model, data, self.robot.full_q(q))
        pin.updateFramePlacements(model, data)
        P = np.array([data.oMf[f].translation for f in self._fids])
        Jf = np.array([pin.getFrameJacobian(model, data, f, self._rf)[:3] for f in self._fids])
        J = Jf[:, :, self._plain_cols] if self._plain_cols is not None else Jf @ self._M
        return P, J

    def points(self, q: np.ndarray) -> np.ndarray:
        """Frame positions at ``q`` (root frame) [m]."""
        return self._kinematics(q)[0]

    def _residual(
        self, P: np.ndarray, J: np.ndarray, targets: np.ndarray, w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        t = self.terms
        pa = P[t.a]
        Ja = J[t.a]
        if self._pair.size:
            pa[self._pair] -= P[t.b[self._pair]]
            Ja[self._pair] -= J[t.b[self._pair]]
        r = (w[:, None] * (pa - self._origin - targets)).ravel()
        Jr = (w[:, None, None] * Ja).reshape(-1, J.shape[2])
        if t.collision_pairs and self.config.collision_weight > 0:
            rc, Jc = [], []
            wc, margin = np.sqrt(self.config.collision_weight), self.config.collision_margin
            for i, j in t.collision_pairs:
                d = P[i] - P[j]
                dist = float(np.linalg.norm(d))
                if dist < margin:
                    u = d / max(dist, 1e-9)
                    rc.append(wc * (margin - dist))
                    Jc.append(-wc * (u @ (J[i] - J[j])))
            if rc:
                r = np.concatenate([r, rc])
                Jr = np.vstack([Jr, np.array(Jc)])
        return r, Jr

    def solve(
        self, targets: np.ndarray, q0: np.ndarray, q_prev: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, SolveStats]:
        """Damped, box-constrained Gauss-Newton from ``q0`` (see the module docstring)."""
        cfg = self.config
        w = self.terms.weights if weights is None else weights
        lo, hi = self.lower, self.upper
        q = np.clip(q0, lo, hi)
        ls = cfg.smooth_weight
        mu = self._mu
        P, J = self._kinematics(q)
        r, Jr = self._residual(P, J, targets, w)
        dprev = q - q_prev
        cost = float(r @ r + ls * dprev @ dprev)
        converged = False
        it = 0
        for it in range(1, cfg.max_iters + 1):  # noqa: B007 - `it` is reported
            g = Jr.T @ r + ls * dprev
            H = Jr.T @ Jr
            # Marquardt damping, scaled by the curvature of each joint, plus the smoothness term.
            H[self._diag] += mu * H[self._diag] + ls + cfg.damping
            # Active set: joints on a bound that the gradient pushes outwards stay there.
            active = ((q <= lo) & (g > 0)) | ((q >= hi) & (g < 0))
            if active.any():
                H[active, :] = 0.0
                H[:, active] = 0.0
                H[active, active] = 1.0
                g[active] = 0.0
            dq = np.linalg.solve(H, g)
            big = float(np.max(np.abs(dq)))
            if big > cfg.max_step:  # trust region: large residuals make Gauss-Newton overshoot
                dq *= cfg.max_step / big
            q_new = np.clip(q - dq, lo, hi)
            P, J = self._kinematics(q_new)
            r_new, Jr_new = self._residual(P, J, targets, w)
            d_new = q_new - q_prev
            cost_new = float(r_new @ r_new + ls * d_new @ d_new)
            if cost_new <= cost:
                step = float(np.max(np.abs(q_new - q)))
                q, r, Jr, dprev, cost = q_new, r_new, Jr_new, d_new, cost_new
                mu = max(mu * 0.5, 1e-6)
                if step < cfg.tol:
                    converged = True
                    break
            else:  # the step raised the cost: more damping, retry from q
                mu = min(mu * 8.0, 1e6)
        self._mu = mu
        return q, SolveStats(it, cost, converged)


class PlacoSolver(Solver):
    """The same objective solved by placo's QP-based kinematics solver (see the module docstring)."""

    def __init__(self, robot: RobotModel, terms: Terms, config: SolverConfig) -> None:
        import placo

        super().__init__(robot, terms, config)
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix=f"dexshare_{robot.name}_")
        with os.fdopen(fd, "w") as fh:
            fh.write(robot.urdf_xml)
        try:
            self.wrapper = placo.RobotWrapper(path, placo.Flags.ignore_collisions)
        finally:
            os.unlink(path)
        self.wrapper.set_T_world_fbase(np.eye(4))
        self.solver = placo.KinematicsSolver(self.wrapper)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(False)
        self.solver.add_regularization_task(1e-9)
        self._tasks: list[Any] = []
        for k in range(terms.n):
            fa = terms.frames[int(terms.a[k])]
            if terms.b[k] < 0:
                task = self.solver.add_position_task(fa, np.zeros(3))
            else:
                task = self.solver.add_relative_position_task(terms.frames[int(terms.b[k])], fa, np.zeros(3))
            task.configure(f"term{k}", "soft", float(terms.weights[k]) ** 2)
            self._tasks.append(task)
        self.joints_task = self.solver.add_joints_task()
        self.joints_task.configure("smooth", "soft", max(config.smooth_weight, 1e-12))

    def _set_q(self, q: np.ndarray) -> None:
        full = dict(zip(self.robot.joint_names, q, strict=True))
        for m in self.robot.mimics:
            full[m.joint] = m.multiplier * full[m.leader] + m.offset
        for name, value in full.items():
            self.wrapper.set_joint(name, float(value))

    def _get_q(self) -> np.ndarray:
        return np.array([self.wrapper.get_joint(n) for n in self.robot.joint_names])

    def points(self, q: np.ndarray) -> np.ndarray:
        """Frame positions at ``q`` (root frame) [m], from placo's model."""
        self._set_q(q)
        self.wrapper.update_kinematics()
        return np.array([self.wrapper.get_T_world_frame(f)[:3, 3] for f in self.terms.frames])

    def solve(
        self, targets: np.ndarray, q0: np.ndarray, q_prev: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, SolveStats]:
        """Iterate placo QPs from ``q0`` until the step is below ``tol`` or ``max_iters``."""
        t = self.terms
        self._set_q(np.clip(q0, self.lower, self.upper))
        self.joints_task.set_joints({n: float(v) for n, v in zip(self.robot.joint_names, q_prev, strict=True)})
        if weights is not None:
            for k, task in enumerate(self._tasks):
                task.configure(f"term{k}", "soft", float(weights[k]) ** 2)
        q = self._get_q()
        it = 0
        converged = False
        for it in range(1, self.config.max_iters + 1):  # noqa: B007 - `it` is reported
            self.wrapper.update_kinematics()
            for k, task in enumerate(self._tasks):
                if t.b[k] < 0:
                    task.target_world = t.origin[k] + targets[k]
                else:
                    R_w_b = self.wrapper.get_T_world_frame(t.frames[int(t.b[k])])[:3, :3]
                    task.target = R_w_b.T @ targets[k]
            self.solver.solve(True)
            q_new = np.clip(self._get_q(), self.lower, self.upper)
            step = float(np.max(np.abs(q_new - q)))
            q = q_new
            if step < self.config.tol:
                converged = True
                break
        self._set_q(q)
        v = self.vectors(q) - targets
        w = t.weights if weights is None else weights
        cost = float(np.sum((w[:, None] * v) ** 2))
        return q, SolveStats(it, cost, converged)


def make_solver(name: str, robot: RobotModel, terms: Terms, config: SolverConfig) -> Solver:
    """A solver by name: ``gn`` (pinocchio Gauss-Newton) or ``placo``."""
    if name == "gn":
        return GaussNewtonSolver(robot, terms, config)
    if name == "placo":
        return PlacoSolver(robot, terms, config)
    raise UnknownChoiceError("solver", name, SOLVERS)
