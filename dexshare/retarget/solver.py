"""Least-squares solvers for keypoint retargeting: a batched Levenberg-Marquardt solver (default) and placo.

Both minimise the same objective over the joint vector ``q`` (in ``RobotModel.joint_names`` order)::

    sum_t || w_t (p_a(q) - p_b(q) - v_t) ||^2  +  smooth_weight || q - q_prev ||^2  +  collision penalties

with the joint limits as hard constraints, where ``p_a`` is a robot frame position in the robot's root frame
and ``p_b`` another frame or a constant point, ``v_t`` the target vector from the human keypoints, and
``q_prev`` the previous frame's answer (the temporal smoothness term is part of the objective, so it trades
off against tracking instead of being a filter applied afterwards).

``LevenbergMarquardtSolver`` (``solver="lm"``; ``"gn"`` is a deprecated alias of it): Gauss-Newton steps with
Marquardt damping, warm-started at the previous answer, on analytic Jacobians from
:class:`dexshare.retarget.chains.FrameKinematics` (the robot's chains extracted from pinocchio once, then forward
kinematics and Jacobians of all fingers in a few batched numpy operations). Joint limits are enforced by an
active-set projection (joints at a bound whose gradient pushes outwards are frozen, the step is solved on the others
and the result projected on the box), so every iterate is inside the limits. The joints fall into independent
*groups* (for a hand: one per finger, unless coupling terms such as DexPilot's thumb-finger vectors or collision
pairs join them); each group has its own damping, accepts or rejects its own step (a step that raises the group's
cost is rejected and its damping increased) and stops on its own: when the cost decrease that the Gauss-Newton model
predicts for its next step, or that its last step achieved, is below ``rtol`` times the group's cost (+ ``atol``).
Stopping per group matters: an unreachable thumb target dominates the hand's total cost and would otherwise hide the
other fingers' progress.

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

from dexshare.errors import InvalidFieldError, MissingDependencyError, RetargetError, UnknownChoiceError

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

SOLVERS = ("lm", "placo")
#: Deprecated solver names still accepted, and the solver each one names.
SOLVER_ALIASES = {"gn": "lm"}
BACKENDS = ("auto", "numba", "numpy")


@dataclass(frozen=True)
class SolverConfig:
    """Options of a retargeting solver.

    Attributes:
        max_iters: Levenberg-Marquardt (or placo QP) iterations per frame at most.
        tol: stop when the largest joint step is below this [rad].
        rtol, atol: (``lm``) stop when the cost decrease of an accepted step, or the one the Gauss-Newton model
            predicts for the next step, is below ``rtol * cost + atol`` [m^2].
        smooth_weight: weight of ``||q - q_prev||^2`` [m^2/rad^2] (temporal smoothness, part of the objective).
        damping: constant Levenberg-Marquardt damping [m^2/rad^2] added to the normal equations (> 0).
        collision_weight: weight of the finger self-collision penalty (0 turns it off).
        collision_margin: minimum distance [m] kept between the fingertip frames of different fingers.
        max_step: largest joint step [rad] of one Levenberg-Marquardt iteration (a trust region).
        mu0, mu_min, mu_up, mu_down: (``lm``) Marquardt damping: initial value, floor, factor on a rejected step,
            factor on an accepted one (the damping is carried from frame to frame).
        backend: (``lm``) ``numba`` (the per-frame loop compiled, :mod:`dexshare.retarget._lm_kernel`), ``numpy``
            (the same algorithm in batched numpy), or ``auto``: numba where it is importable and no collision
            penalty is on, numpy otherwise. Both give the same answers to round-off.

    """

    max_iters: int = 30
    tol: float = 1e-3
    smooth_weight: float = 3e-5
    damping: float = 1e-9
    collision_weight: float = 0.0
    collision_margin: float = 0.02
    max_step: float = 0.2
    rtol: float = 1e-3
    atol: float = 1e-10
    mu0: float = 1e-3
    mu_min: float = 1e-6
    mu_up: float = 8.0
    mu_down: float = 0.5
    backend: str = "auto"

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise UnknownChoiceError("lm solver backend", self.backend, BACKENDS)
        if not (isinstance(self.max_iters, int) and self.max_iters >= 1):
            raise InvalidFieldError("max_iters", self.max_iters, "an integer >= 1")
        if not (np.isfinite(self.damping) and self.damping > 0):
            raise InvalidFieldError("damping", self.damping, "a finite number > 0 (keeps H positive definite)")
        for name in ("tol", "smooth_weight", "collision_weight", "collision_margin", "max_step", "rtol"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidFieldError(name, value, "a finite number >= 0")
        for name in ("atol", "mu0", "mu_min"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidFieldError(name, value, "a finite number >= 0")
        if not (np.isfinite(self.mu_up) and self.mu_up > 1):
            raise InvalidFieldError("mu_up", self.mu_up, "a finite number > 1")
        if not (np.isfinite(self.mu_down) and 0 < self.mu_down < 1):
            raise InvalidFieldError("mu_down", self.mu_down, "a number in (0, 1)")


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
    """How a solve went: iterations, final cost, whether it converged, kinematics evaluations (FK + Jacobians)."""

    iterations: int
    cost: float
    converged: bool
    evaluations: int = 0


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

    def reset(self) -> None:  # noqa: B027 - a no-op unless the solver carries state between frames
        """Forget what the solver carries from frame to frame (the damping of :class:`LevenbergMarquardtSolver`)."""

    @abc.abstractmethod
    def points(self, q: np.ndarray) -> np.ndarray:
        """Positions (len(frames), 3) [m] of the terms' frames at ``q``."""

    def errors(self, q: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Distance (T,) [m] of each term's robot vector at ``q`` from its target (T, 3) [m] (unweighted)."""
        return np.linalg.norm(self.vectors(q) - np.asarray(targets, dtype=float), axis=1)

    def vectors(self, q: np.ndarray) -> np.ndarray:
        """The terms' robot vectors ``p_a - p_b`` (T, 3) [m] at ``q``."""
        P = self.points(q)
        t = self.terms
        base = np.where((t.b >= 0)[:, None], P[np.maximum(t.b, 0)], t.origin)
        return P[t.a] - base


class LevenbergMarquardtSolver(Solver):
    """Levenberg-Marquardt with box constraints on batched numpy kinematics (see the module docstring).

    The kinematics (:class:`dexshare.retarget.chains.FrameKinematics`) give all frame positions and Jacobians in
    a few stacked numpy operations; one constant selection matrix turns them into the terms' vectors and
    Jacobians (``+1`` on a term's frame, ``-1`` on its origin frame), so that vector, position and DexPilot
    terms share one code path and the normal equations of all fingers are one small dense solve (a hand's
    Hessian is block-diagonal per finger unless coupling terms fill it).
    """

    def __init__(self, robot: RobotModel, terms: Terms, config: SolverConfig) -> None:
        from dexshare.retarget.chains import FrameKinematics

        super().__init__(robot, terms, config)
        self.kin = FrameKinematics(robot, terms.frames)
        T, K = terms.n, len(terms.frames)
        # S (K, T): vectors = P^T S - origin^T; term Jacobians = Jt S.
        self._S = np.zeros((K, T))
        self._S[terms.a, np.arange(T)] = 1.0
        pair = np.flatnonzero(terms.b >= 0)
        self._S[terms.b[pair], pair] -= 1.0
        self._originT = np.where((terms.b < 0)[:, None], terms.origin, 0.0).T.copy()  # (3, T)
        self._diag = np.diag_indices(robot.nq)
        self._collide = bool(terms.collision_pairs) and config.collision_weight > 0
        # The last kernel solve: (its answer q, its frame positions, its targets, the errors there).
        self._last: tuple[bytes, np.ndarray, bytes, np.ndarray] | None = None
        self._make_groups()
        self._mu = np.full(self._n_groups, config.mu0)  # Marquardt damping per group, carried between frames
        #: why ``auto`` fell back to numpy, if it did (empty otherwise).
        self.backend_note = ""
        self.backend = self._pick_backend(config.backend)
        if self.backend == "numba":
            self._pack_kernel()

    def reset(self) -> None:
        """Restart the per-group damping at ``mu0`` (after a retargeter reset, same inputs give same answers)."""
        self._mu = np.full(self._n_groups, self.config.mu0)
        self._last = None

    def _pick_backend(self, wanted: str) -> str:
        if wanted == "numpy" or (wanted == "auto" and self._collide):
            return "numpy"
        if wanted == "numba" and self._collide:
            raise UnknownChoiceError("lm backend with collision penalties", wanted, ("auto", "numpy"))
        try:
            from dexshare.retarget import _lm_kernel  # noqa: F401 - imports numba, sets up its on-disk cache
        except (ImportError, RuntimeError) as exc:  # numba missing, or no writable cache location
            if wanted == "numba":
                raise MissingDependencyError(
                    "numba", f"pip install numba==0.68.1 (a dexshare dependency); importing it failed: {exc}"
                ) from None
            self.backend_note = f"numba unavailable ({type(exc).__name__}: {exc}); using the numpy backend"
            return "numpy"
        return "numba"

    def _pack_kernel(self) -> None:
        """The kinematics, terms and groups as the flat arrays :func:`_lm_kernel.lm_solve` takes."""
        from dexshare.retarget import _lm_kernel

        kin = self.kin
        nj, K = kin._nj, len(kin.frames)
        kin_i = np.zeros((4, max(nj, K, 1)), dtype=np.int64)
        kin_i[0, :nj], kin_i[1, :nj], kin_i[2, :nj] = kin._qidx, kin._parent, kin._prismatic
        kin_i[3, :K] = kin._fparent
        cfg = self.config
        kcfg = [cfg.smooth_weight, cfg.damping, cfg.max_step, cfg.rtol, cfg.atol, cfg.tol]
        kcfg += [cfg.mu_down, cfg.mu_min, cfg.mu_up]
        # Everything but the frame's targets, starts, weights, damping and outputs, in lm_solve's order; built
        # once (the per-frame call only unpacks it).
        self._kargs = (
            np.stack([self.terms.a, np.where(self.terms.b >= 0, self.terms.b, -1)]).astype(np.int64),
            self._originT,
            self.lower,
            self.upper,
            kin_i,
            np.stack([kin._mult, kin._off]) if nj else np.zeros((2, 1)),
            np.ascontiguousarray(kin._basis),
            np.ascontiguousarray(kin._fpoint[:, :, 0]),
            kin._axis,
            kin.ancestry,
            K,
            self._joint_group.astype(np.int64),
            self._row_group.astype(np.int64),
            self._n_groups,
            np.array(kcfg),
            cfg.max_iters,
        )
        self._out = (np.empty((K, 3)), np.empty(self.terms.n))  # the kernel's frame positions and errors
        self._kernel = _lm_kernel.lm_solve

    def _make_groups(self) -> None:
        """Independent groups of joints (union-find): joints moving frames of one term (or collision pair)."""
        anc, nq, t = self.kin.ancestry @ self.kin.Q != 0, self.robot.nq, self.terms
        parent = list(range(nq))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        def union(joints: np.ndarray) -> None:
            for j in joints[1:]:
                parent[find(int(j))] = find(int(joints[0]))

        links = [np.flatnonzero(anc[a] | (anc[b] if b >= 0 else False)) for a, b in zip(t.a, t.b, strict=True)]
        if self._collide:
            links += [np.flatnonzero(anc[i] | anc[j]) for i, j in t.collision_pairs]
        for joints in links:
            if joints.size:
                union(joints)
        roots = sorted({find(j) for j in range(nq)})
        self._joint_group = np.array([roots.index(find(j)) for j in range(nq)], dtype=int)
        self._n_groups = len(roots)
        # (G, largest group) joint indices, padded by repeating a member, for per-group maxima.
        members = [np.flatnonzero(self._joint_group == g) for g in range(len(roots))]
        width = max(m.size for m in members)
        self._group_joints = np.array([np.resize(m, width) for m in members], dtype=int)
        # Group of each residual row (layout (3, T) raveled); a term that moves with no joint: group G (ignored).
        term_group = np.array([self._joint_group[j[0]] if j.size else len(roots) for j in links[: t.n]], dtype=int)
        self._row_group = np.tile(term_group, 3)
        pairs = links[t.n :]
        self._collision_group = int(self._joint_group[pairs[0][0]]) if pairs and pairs[0].size else len(roots)
        if self._collide and len({int(self._joint_group[p[0]]) for p in pairs if p.size}) > 1:
            raise RetargetError("internal: collision pairs span several groups")  # pragma: no cover

    def points(self, q: np.ndarray) -> np.ndarray:
        """Frame positions at ``q`` (root frame) [m] (those of the last solve's answer are kept, not recomputed)."""
        q = np.asarray(q, dtype=float)
        if self._last is not None and q.tobytes() == self._last[0]:
            return self._last[1].copy()
        return self.kin.positions(q).copy()

    def vectors(self, q: np.ndarray) -> np.ndarray:
        """The terms' robot vectors ``p_a - p_b`` (T, 3) [m] at ``q``."""
        return (self.points(q).T @ self._S - self._originT).T

    def errors(self, q: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Distance (T,) [m] of each term's robot vector at ``q`` from its target (T, 3) [m] (unweighted).

        At the last solve's answer and targets, the errors the compiled solve computed there (not recomputed).
        """
        q, targets = np.asarray(q, dtype=float), np.asarray(targets, dtype=float)
        last = self._last
        if last is not None and q.tobytes() == last[0] and targets.tobytes() == last[2]:
            return last[3].copy()
        return super().errors(q, targets)

    def _residual(
        self, q: np.ndarray, targetsT: np.ndarray, w: np.ndarray, Sw: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Weighted residual (3T [+ C],) and its Jacobian (nq, 3T [+ C]) at ``q``."""
        P, Jt = self.kin.jacobians(q)
        r = ((P.T @ self._S - self._originT - targetsT) * w).ravel()
        Jr = (Jt @ Sw).reshape(Jt.shape[0], -1)
        if self._collide:
            rc, Jc = [], []
            wc, margin = np.sqrt(self.config.collision_weight), self.config.collision_margin
            for i, j in self.terms.collision_pairs:
                d = P[i] - P[j]
                dist = float(np.linalg.norm(d))
                if dist < margin:
                    u = d / max(dist, 1e-9)
                    rc.append(wc * (margin - dist))
                    Jc.append(-wc * (Jt[:, :, i] - Jt[:, :, j]) @ u)
            if rc:
                r = np.concatenate([r, rc])
                Jr = np.hstack([Jr, np.array(Jc).T])
        return r, Jr

    def solve(
        self, targets: np.ndarray, q0: np.ndarray, q_prev: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, SolveStats]:
        """Damped, box-constrained Levenberg-Marquardt from ``q0`` (see :meth:`_solve_numpy`)."""
        if self.backend == "numpy":
            return self._solve_numpy(targets, q0, q_prev, weights)
        w = self.terms.weights if weights is None else np.asarray(weights, dtype=float)
        targets = np.asarray(targets, dtype=float)
        q = np.empty(self.robot.nq)
        P, err = self._out  # overwritten by each solve: what _last refers to is forgotten first
        self._last = None
        ab, originT, lo, hi, kin_i, kin_f, basis, fpoint, axis, anc, nk, jg, rg, G, cfg, max_iters = self._kargs
        it, cost, converged, evals, finite = self._kernel(
            targets, np.asarray(q0, dtype=float), np.asarray(q_prev, dtype=float), w, ab, originT, lo, hi, self._mu,
            kin_i, kin_f, basis, fpoint, axis, anc, nk, jg, rg, G, cfg, max_iters, q, P, err,
        )  # fmt: skip
        if not finite:  # cannot happen with finite targets; never hand out a non-finite command
            raise RetargetError(f"lm solver: non-finite joints {q} from targets {targets.tolist()}")
        self._last = (q.tobytes(), P, targets.tobytes(), err)
        return q, SolveStats(it, cost, converged, evals)

    def _solve_numpy(
        self, targets: np.ndarray, q0: np.ndarray, q_prev: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, SolveStats]:
        """Damped, box-constrained Levenberg-Marquardt from ``q0``, one damping and stopping test per group.

        A group (usually a finger) stops when the decrease the Gauss-Newton model predicts for its next step, or
        the decrease its last accepted step achieved, is below ``rtol * cost_g + atol``, or its largest joint
        step is below ``tol``; the solve stops when every group has (or at ``max_iters``).
        """
        cfg = self.config
        w = self.terms.weights if weights is None else np.asarray(weights, dtype=float)
        Sw = self._S * w
        targetsT = np.asarray(targets, dtype=float).T
        lo, hi = self.lower, self.upper
        jg, G = self._joint_group, self._n_groups
        q = np.clip(q0, lo, hi)
        ls = cfg.smooth_weight
        mu = self._mu.copy()
        r, Jr = self._residual(q, targetsT, w, Sw)
        dprev = q - q_prev
        cost = self._group_cost(r, dprev)
        done = np.zeros(G, dtype=bool)
        evals = 1
        it = 0
        for it in range(1, cfg.max_iters + 1):  # noqa: B007 - `it` is reported
            g = Jr @ r + ls * dprev
            Hgn = Jr @ Jr.T
            Hgn[self._diag] += ls
            H = Hgn.copy()
            # Marquardt damping, scaled by the curvature of each joint, plus a small constant.
            H[self._diag] += mu[jg] * Hgn[self._diag] + cfg.damping
            # Active set: joints on a bound that the gradient pushes outwards stay there; so do finished groups.
            frozen = ((q <= lo) & (g > 0)) | ((q >= hi) & (g < 0)) | done[jg]
            if frozen.any():
                H[frozen, :] = 0.0
                H[:, frozen] = 0.0
                H[frozen, frozen] = 1.0
                g[frozen] = 0.0
            dq = np.linalg.solve(H, g)
            big = np.abs(dq)[self._group_joints].max(axis=1)
            scale = np.minimum(1.0, cfg.max_step / np.maximum(big, 1e-300))  # trust region per group
            dq *= scale[jg]
            predicted = np.bincount(jg, dq * (2.0 * g - Hgn @ dq), minlength=G)
            threshold = cfg.rtol * cost + cfg.atol
            done |= predicted <= threshold
            if done.all():
                break
            dq[done[jg]] = 0.0
            q_new = np.minimum(np.maximum(q - dq, lo), hi)
            r_new, Jr_new = self._residual(q_new, targetsT, w, Sw)
            evals += 1
            d_new = q_new - q_prev
            cost_new = self._group_cost(r_new, d_new)
            accept = (cost_new <= cost) & ~done
            if accept.all() or (accept | done).all():
                q, r, Jr, dprev = q_new, r_new, Jr_new, d_new
            else:
                q = np.where(accept[jg], q_new, q)
                dprev = q - q_prev
                if r_new.shape == r.shape and not self._collide:
                    padded = np.zeros(G + 1, dtype=bool)  # group G: rows that no joint moves
                    padded[:G] = accept
                    rows = padded[self._row_group]
                    r = np.where(rows, r_new, r)
                    Jr = np.where(rows[None, :], Jr_new, Jr)
                else:  # collision rows come and go: evaluate the mixed configuration
                    r, Jr = self._residual(q, targetsT, w, Sw)
                    evals += 1
            step = np.abs(dq)[self._group_joints].max(axis=1)
            done |= accept & ((step < cfg.tol) | (cost - cost_new <= threshold))
            cost = np.where(accept, cost_new, cost)
            mu = np.where(accept, np.maximum(mu * cfg.mu_down, cfg.mu_min), mu)
            mu = np.where(~accept & ~done, np.minimum(mu * cfg.mu_up, 1e6), mu)
            if done.all():
                break
        self._mu = mu
        return q, SolveStats(it, float(cost.sum()), bool(done.all()), evals)

    def _group_cost(self, r: np.ndarray, dprev: np.ndarray) -> np.ndarray:
        """Cost (G,) of each group: its residual rows squared plus its joints' smoothness term."""
        rg = self._row_group
        if r.shape[0] > rg.shape[0]:  # collision rows: their groups follow the pairs (all coupled groups)
            rg = np.concatenate([rg, np.full(r.shape[0] - rg.shape[0], self._collision_group)])
        cost = np.bincount(rg, r * r, minlength=self._n_groups + 1)[: self._n_groups]
        return cost + self.config.smooth_weight * np.bincount(self._joint_group, dprev * dprev, self._n_groups)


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
    """A solver by name: ``lm`` (batched Levenberg-Marquardt; ``gn`` is a deprecated alias) or ``placo``."""
    name = SOLVER_ALIASES.get(name, name)
    if name == "lm":
        return LevenbergMarquardtSolver(robot, terms, config)
    if name == "placo":
        return PlacoSolver(robot, terms, config)
    raise UnknownChoiceError("solver", name, SOLVERS)


#: Deprecated name of :class:`LevenbergMarquardtSolver`.
GaussNewtonSolver = LevenbergMarquardtSolver
