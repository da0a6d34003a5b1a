"""Batched numpy forward kinematics and analytic position Jacobians of a few robot frames.

``FrameKinematics`` reads, once, from the robot's pinocchio model the joints on the paths from the root to a
list of frames (their placements ``T_parent_joint`` at q = 0, axes, types, which ``q`` entry drives them and
how: ``theta = multiplier * q[i] + offset``, so mimic joints are covered), and the frames' placements on their
parent joints. After that every evaluation is a handful of numpy operations on stacked arrays, with no Python
loop over joints or fingers:

- all joint motions ``exp(theta_j [a_j])`` at once (Rodrigues), one batched product ``T_parent_joint @ exp``;
- the world poses level by level down the tree (one batched matrix product per depth, all fingers together:
  a hand with 4-joint fingers needs 4 products whatever the number of fingers);
- the frame positions from their parent joints' poses;
- the Jacobian columns ``z_j x (p_k - o_j)`` (revolute) or ``z_j`` (prismatic) of every (joint, frame) pair on
  the same chain, as one batched skew-matrix product, masked by the ancestry table.

It matches pinocchio's ``framesForwardKinematics`` / ``getFrameJacobian(LOCAL_WORLD_ALIGNED)`` to round-off
(checked to 1e-9 in ``tests/test_retarget_chains.py``); frames are expressed in the model's root (the URDF root).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dexshare.errors import RetargetError

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

# Levi-Civita tensor as a (3, 9) matrix: (z @ _EPS).reshape(3, 3) is the skew matrix [z]x.
_EPS = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPS[_k, _i, _j] = -1.0  # [z]x[i, j] = -eps_ijk z_k
    _EPS[_k, _j, _i] = 1.0
_EPS9 = _EPS.reshape(3, 9)


def _skew(v: np.ndarray) -> np.ndarray:
    """Skew matrices (..., 3, 3) of vectors (..., 3)."""
    return (v @ _EPS9).reshape(*v.shape[:-1], 3, 3)


class FrameKinematics:
    """Positions and position Jacobians of ``frames`` of ``robot`` as functions of ``q`` (``joint_names`` order).

    Args:
        robot: the loaded robot (only revolute and prismatic joints, as :class:`RobotModel` guarantees).
        frames: frame names (``RobotModel.frame_names``).

    Attributes:
        frames: the frames, in the row order of :meth:`positions`.
        joint_ids: pinocchio ids of the joints used, sorted by depth in the tree.
        ancestry: (K, nj) bool: joint j moves frame k.
        Q: (nj, nq) d theta / d q of every joint used (1 for a joint of ``q``, the multiplier for a mimic).

    """

    def __init__(self, robot: RobotModel, frames: list[str] | tuple[str, ...]) -> None:
        model = robot.model
        self.frames = tuple(frames)
        fids = [robot._frame_ids[f] for f in self.frames]
        parents = [int(model.frames[f].parentJoint) for f in fids]
        used: set[int] = set()
        depth: dict[int, int] = {}
        for jid in parents:
            chain = []
            while jid > 0:
                chain.append(jid)
                jid = int(model.parents[jid])
            used.update(chain)
            for d, j in enumerate(reversed(chain)):
                depth[j] = d
        # Depth-major order; within a depth, in the order of the parents, so that a level's parents are, for
        # serial chains, exactly the previous level (a slice, no gather).
        order: list[int] = []
        for d in range(max(depth.values()) + 1 if depth else 0):
            rank = {j: i for i, j in enumerate(order)}
            level = [j for j in used if depth[j] == d]
            order += sorted(level, key=lambda j: (rank.get(int(model.parents[j]), -1), j))
        self.joint_ids = tuple(order)
        nj = len(order)
        pos = {j: i for i, j in enumerate(order)}
        self._nj = nj
        # Joint structure: parent (index in order, nj = the root), placement, axis, prismatic flag, q map.
        self._parent = np.array([pos.get(int(model.parents[j]), nj) for j in order], dtype=int)
        self._M = np.array([model.jointPlacements[j].homogeneous for j in order]).reshape(nj, 4, 4)
        axes, prismatic = [], []
        for j in order:
            jm = model.joints[j]
            jd = jm.createData()
            jm.calc(jd, np.zeros(jm.nq))
            S = np.asarray(jd.S).ravel()
            lin, ang = S[:3], S[3:]
            if np.linalg.norm(ang) > 0.5:
                axes.append(ang)
                prismatic.append(False)
            elif np.linalg.norm(lin) > 0.5:
                axes.append(lin)
                prismatic.append(True)
            else:  # pragma: no cover - RobotModel admits only 1-DoF revolute / prismatic joints
                raise RetargetError(f"joint {model.names[j]!r}: only revolute and prismatic joints are supported")
        self._axis = np.array(axes, dtype=float).reshape(nj, 3)
        self._prismatic = np.array(prismatic, dtype=bool)
        self._any_prismatic = bool(self._prismatic.any())
        # The joint motion exp(theta [a]) is linear in (1, sin, cos, theta) (Rodrigues; a prismatic joint uses
        # 1 and theta), and so is the local transform T_parent_joint = M exp(...): one basis (nj, 4, 16).
        Kx = _skew(self._axis)
        Kx2 = Kx @ Kx
        basis = np.zeros((nj, 4, 4, 4))
        basis[:, 0] = np.eye(4)
        rev = ~self._prismatic
        basis[rev, 0, :3, :3] += Kx2[rev]
        basis[rev, 1, :3, :3] = Kx[rev]
        basis[rev, 2, :3, :3] = -Kx2[rev]
        basis[self._prismatic, 3, :3, 3] = self._axis[self._prismatic]
        self._basis = (self._M[:, None] @ basis).reshape(nj, 4, 16)
        self._coef = np.ones((nj, 1, 4))
        mimic = {m.joint: m for m in robot.mimics}
        self._qidx = np.zeros(nj, dtype=int)
        self._mult = np.zeros(nj)
        self._off = np.zeros(nj)
        neutral_full = robot.full_q(robot.neutral())
        for i, j in enumerate(order):
            name = str(model.names[j])
            if name in robot.joint_names:
                self._qidx[i], self._mult[i] = robot.joint_names.index(name), 1.0
            elif name in mimic:
                m = mimic[name]
                self._qidx[i], self._mult[i], self._off[i] = robot.joint_names.index(m.leader), m.multiplier, m.offset
            else:  # a joint left out of action_joints: held where RobotModel.full_q holds it
                self._off[i] = neutral_full[model.idx_qs[j]]
        self.Q = np.zeros((nj, robot.nq))
        np.add.at(self.Q, (np.arange(nj), self._qidx), self._mult)
        self._QT = np.ascontiguousarray(self.Q.T)
        # Levels: joints of equal depth are contiguous in `order`.
        depths = np.array([depth[j] for j in order], dtype=int)
        self._levels: list[tuple[slice, slice | np.ndarray | None]] = []
        prev: np.ndarray | None = None
        for d in range(int(depths.max()) + 1 if nj else 0):
            idx = np.flatnonzero(depths == d)
            par = self._parent[idx]
            src: slice | np.ndarray | None = par
            if np.all(par == nj):
                src = None  # children of the root: T_root_joint = local
            elif prev is not None and np.array_equal(par, prev):
                src = slice(int(prev[0]), int(prev[-1]) + 1)
            self._levels.append((slice(int(idx[0]), int(idx[-1]) + 1), src))
            prev = idx
        # Frames: parent joint (index in order, nj = the root) and placement on it.
        self._fparent = np.array([pos.get(p, nj) for p in parents], dtype=int)
        place = np.array([model.frames[f].placement.homogeneous for f in fids]).reshape(-1, 4, 4)
        self._fpoint = np.ascontiguousarray(place[:, :, 3:4])  # (K, 4, 1) homogeneous point on the parent
        K = len(self.frames)
        self.ancestry = np.zeros((K, nj), dtype=bool)
        for k, jid in enumerate(parents):
            while jid > 0:
                self.ancestry[k, pos[jid]] = True
                jid = int(model.parents[jid])
        self._anc_T = self.ancestry.T[:, None, :].astype(float)  # (nj, 1, K)
        # Buffers: world poses of the joints, plus the root (identity) at index nj.
        self._Tw = np.tile(np.eye(4), (nj + 1, 1, 1))
        self._qkey: bytes | None = None

    @property
    def nq(self) -> int:
        """Length of ``q``."""
        return int(self.Q.shape[1])

    def _forward(self, q: np.ndarray) -> np.ndarray:
        """World poses (nj + 1, 4, 4) of the joints at ``q`` (the last one is the root)."""
        key = q.tobytes()
        if key == self._qkey:
            return self._Tw
        coef = self._coef[:, 0]
        theta = np.multiply(q[self._qidx], self._mult, out=coef[:, 3])
        theta += self._off
        np.sin(theta, out=coef[:, 1])
        np.cos(theta, out=coef[:, 2])
        local = (self._coef @ self._basis).reshape(-1, 4, 4)
        Tw = self._Tw
        for sl, src in self._levels:
            if src is None:
                Tw[sl] = local[sl]
            else:
                np.matmul(Tw[src], local[sl], out=Tw[sl])
        self._qkey = key
        return Tw

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Frame positions (K, 3) [m] in the root frame at ``q`` (nq,)."""
        Tw = self._forward(np.asarray(q, dtype=float))
        return (Tw[self._fparent] @ self._fpoint)[:, :3, 0]

    def jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Frame positions (K, 3) [m] and their Jacobians, as ``Jt`` (nq, 3, K): ``Jt[:, :, k] = dp_k/dq``^T.

        The joint-major layout (joint, xyz, frame) is the one the solvers contract over.
        """
        q = np.asarray(q, dtype=float)
        Tw = self._forward(q)
        P = (Tw[self._fparent] @ self._fpoint)[:, :3, 0]
        Tj = Tw[: self._nj]
        z = (Tj[:, :3, :3] @ self._axis[:, :, None])[..., 0]  # (nj, 3) world axes
        o = Tj[:, :3, 3]  # (nj, 3) world origins
        Z = _skew(z)  # (nj, 3, 3)
        # z x (p_k - o_j) = [z]x p_k - z x o_j, for all (j, k) at once.
        Jj = Z @ P.T - (Z @ o[:, :, None])  # (nj, 3, K)
        if self._any_prismatic:
            Jj[self._prismatic] = z[self._prismatic, :, None]
        Jj *= self._anc_T
        # Joints -> q columns (mimic multipliers; joints outside q drop out).
        K = P.shape[0]
        Jq = (self._QT @ Jj.reshape(self._nj, 3 * K)).reshape(-1, 3, K)  # (nq, 3, K)
        return P, Jq
