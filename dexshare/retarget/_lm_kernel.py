"""The ``lm`` solver's loop compiled with numba: the same algorithm as ``LevenbergMarquardtSolver._solve_numpy``.

Pure numpy spends ~1 us of interpreter and dispatch overhead per array operation, and one Levenberg-Marquardt
iteration needs ~60 of them on arrays of 16 joints; compiled, an iteration is a few hundred nanoseconds. The
kernel does exactly what the numpy path does (forward kinematics level by level, Jacobian columns
``z_j x (p_k - o_j)``, term residuals (two frames per term), per-group damping, active set, trust region, stopping
tests), so ``tests/test_retarget_solver.py`` can compare the two. Collision penalties (rows that come and go)
stay on the numpy path. Imported only when an ``lm`` solver is built (numba is not imported by
``import dexshare``); compiled once per machine and cached (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False, nogil=True)
def _kinematics(q, kin_i, kin_f, basis, fpoint, axis, anc, P, Jq, Tw, with_jac):  # pragma: no cover - compiled
    """Frame positions P (K, 3) and, if ``with_jac``, Jacobians Jq (nq, 3, K) at q; Tw (nj + 1, 4, 4) is scratch."""
    nj = basis.shape[0]
    K = fpoint.shape[0]
    nq = q.shape[0]
    qidx = kin_i[0, :nj]
    parent = kin_i[1, :nj]
    prismatic = kin_i[2, :nj]
    fparent = kin_i[3, :K]
    mult = kin_f[0, :nj]
    off = kin_f[1, :nj]
    local = np.empty(16)
    for j in range(nj):
        th = q[qidx[j]] * mult[j] + off[j]
        c0, c1, c2, c3 = 1.0, np.sin(th), np.cos(th), th
        for e in range(16):
            local[e] = c0 * basis[j, 0, e] + c1 * basis[j, 1, e] + c2 * basis[j, 2, e] + c3 * basis[j, 3, e]
        p = parent[j]
        for a in range(4):
            for b in range(4):
                s = 0.0
                for m in range(4):
                    s += Tw[p, a, m] * local[m * 4 + b]
                Tw[j, a, b] = s
    for k in range(K):
        p = fparent[k]
        for a in range(3):
            P[k, a] = Tw[p, a, 0] * fpoint[k, 0] + Tw[p, a, 1] * fpoint[k, 1] + Tw[p, a, 2] * fpoint[k, 2] + Tw[p, a, 3]
    if not with_jac:
        return
    # Jacobian columns straight into q columns: Jq[qidx[j]] += mult[j] * (z_j x (p_k - o_j)) (mimic: mult).
    for i in range(nq):
        for a in range(3):
            for k in range(K):
                Jq[i, a, k] = 0.0
    for j in range(nj):
        m = mult[j]
        if m == 0.0:
            continue  # a joint held outside q
        i = qidx[j]
        z0 = Tw[j, 0, 0] * axis[j, 0] + Tw[j, 0, 1] * axis[j, 1] + Tw[j, 0, 2] * axis[j, 2]
        z1 = Tw[j, 1, 0] * axis[j, 0] + Tw[j, 1, 1] * axis[j, 1] + Tw[j, 1, 2] * axis[j, 2]
        z2 = Tw[j, 2, 0] * axis[j, 0] + Tw[j, 2, 1] * axis[j, 1] + Tw[j, 2, 2] * axis[j, 2]
        o0, o1, o2 = Tw[j, 0, 3], Tw[j, 1, 3], Tw[j, 2, 3]
        for k in range(K):
            if anc[k, j]:
                if prismatic[j]:
                    Jq[i, 0, k] += m * z0
                    Jq[i, 1, k] += m * z1
                    Jq[i, 2, k] += m * z2
                else:
                    d0, d1, d2 = P[k, 0] - o0, P[k, 1] - o1, P[k, 2] - o2
                    Jq[i, 0, k] += m * (z1 * d2 - z2 * d1)
                    Jq[i, 1, k] += m * (z2 * d0 - z0 * d2)
                    Jq[i, 2, k] += m * (z0 * d1 - z1 * d0)


@njit(cache=True, fastmath=False, nogil=True)
def _residual(
    q, targetsT, w, ab, originT, kin_i, kin_f, basis, fpoint, axis, anc, r, Jr, P, Jq, Tw
):  # pragma: no cover
    """Weighted residual r (3T,) and Jr (nq, 3T) at q, layout (3, T) raveled as in the numpy path.

    Term t is ``P[ab[0, t]] - P[ab[1, t]]`` (or ``- originT[:, t]`` where ``ab[1, t] < 0``).
    """
    _kinematics(q, kin_i, kin_f, basis, fpoint, axis, anc, P, Jq, Tw, True)
    T = ab.shape[1]
    nq = q.shape[0]
    for t in range(T):
        ka, kb, wt = ab[0, t], ab[1, t], w[t]
        for a in range(3):
            v = P[ka, a] - originT[a, t]
            if kb >= 0:
                v -= P[kb, a]
            r[a * T + t] = (v - targetsT[a, t]) * wt
            for i in range(nq):
                jv = Jq[i, a, ka]
                if kb >= 0:
                    jv -= Jq[i, a, kb]
                Jr[i, a * T + t] = jv * wt


@njit(cache=True, fastmath=False, nogil=True)
def _group_cost(r, dprev, row_group, joint_group, G, ls, out):  # pragma: no cover - compiled
    for g in range(G):
        out[g] = 0.0
    for i in range(r.shape[0]):
        g = row_group[i]
        if g < G:
            out[g] += r[i] * r[i]
    for j in range(dprev.shape[0]):
        out[joint_group[j]] += ls * dprev[j] * dprev[j]


@njit(cache=True, fastmath=False, nogil=True)
def _cholesky_solve(H, g, out):  # pragma: no cover - compiled
    """Solve H x = g for a symmetric positive definite H (in place on H)."""
    n = H.shape[0]
    for j in range(n):
        s = H[j, j]
        for m in range(j):
            s -= H[j, m] * H[j, m]
        if s <= 0.0:
            s = 1e-300
        d = np.sqrt(s)
        H[j, j] = d
        for i in range(j + 1, n):
            s = H[i, j]
            for m in range(j):
                s -= H[i, m] * H[j, m]
            H[i, j] = s / d
    for i in range(n):
        s = g[i]
        for m in range(i):
            s -= H[i, m] * out[m]
        out[i] = s / H[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for m in range(i + 1, n):
            s -= H[m, i] * out[m]
        out[i] = s / H[i, i]


@njit(cache=True, fastmath=False, nogil=True)
def lm_solve(  # pragma: no cover - compiled
    targets, q0, q_prev, w, ab, originT, lo, hi, mu, kin_i, kin_f, basis, fpoint, axis, anc, nk,
    joint_group, row_group, G, cfg, max_iters, q_out, P_out, err_out,
):  # fmt: skip
    """One frame: returns (iterations, cost, converged, evaluations, finite); writes q_out, P_out, err_out and mu.

    P_out (K, 3) are the frame positions at q_out, err_out (T,) the distance [m] of each term's vector there from
    its target (unweighted), ``finite`` whether q_out is; mu (G,) is the damping carried to the next frame.

    cfg = [smooth_weight, damping, max_step, rtol, atol, tol, mu_down, mu_min, mu_up].
    """
    ls, damping, max_step, rtol, atol, tol = cfg[0], cfg[1], cfg[2], cfg[3], cfg[4], cfg[5]
    mu_down, mu_min, mu_up = cfg[6], cfg[7], cfg[8]
    nq = q0.shape[0]
    K, T = nk, ab.shape[1]
    nj = basis.shape[0]
    targetsT = targets.T.copy()
    P = np.empty((K, 3))
    Jq = np.empty((nq, 3, K))
    Tw = np.zeros((nj + 1, 4, 4))
    for a in range(4):
        Tw[nj, a, a] = 1.0
    q = np.empty(nq)
    for i in range(nq):
        q[i] = min(max(q0[i], lo[i]), hi[i])
    r = np.empty(3 * T)
    Jr = np.empty((nq, 3 * T))
    r_new = np.empty(3 * T)
    Jr_new = np.empty((nq, 3 * T))
    _residual(q, targetsT, w, ab, originT, kin_i, kin_f, basis, fpoint, axis, anc, r, Jr, P, Jq, Tw)
    dprev = q - q_prev
    cost = np.empty(G)
    _group_cost(r, dprev, row_group, joint_group, G, ls, cost)
    cost_new = np.empty(G)
    done = np.zeros(G, dtype=np.bool_)
    evals = 1
    it = 0
    g = np.empty(nq)
    Hgn = np.empty((nq, nq))
    H = np.empty((nq, nq))
    dq = np.empty(nq)
    q_new = np.empty(nq)
    big = np.empty(G)
    pred = np.empty(G)
    accept = np.zeros(G, dtype=np.bool_)
    frozen = np.zeros(nq, dtype=np.bool_)
    n3 = 3 * T
    for it in range(1, max_iters + 1):  # noqa: B007 - `it` is returned
        for i in range(nq):
            s = 0.0
            for m in range(n3):
                s += Jr[i, m] * r[m]
            g[i] = s + ls * dprev[i]
            for j in range(i + 1):
                s = 0.0
                for m in range(n3):
                    s += Jr[i, m] * Jr[j, m]
                Hgn[i, j] = s
                Hgn[j, i] = s
            Hgn[i, i] += ls
        for i in range(nq):
            frozen[i] = (q[i] <= lo[i] and g[i] > 0) or (q[i] >= hi[i] and g[i] < 0) or done[joint_group[i]]
        for i in range(nq):
            for j in range(nq):
                H[i, j] = 0.0 if (frozen[i] or frozen[j]) else Hgn[i, j]
            if frozen[i]:
                H[i, i] = 1.0
                g[i] = 0.0
            else:
                H[i, i] += mu[joint_group[i]] * Hgn[i, i] + damping
        _cholesky_solve(H, g, dq)
        for gr in range(G):
            big[gr] = 0.0
            pred[gr] = 0.0
        for i in range(nq):
            big[joint_group[i]] = max(big[joint_group[i]], abs(dq[i]))
        for i in range(nq):
            sc = min(1.0, max_step / max(big[joint_group[i]], 1e-300))
            dq[i] *= sc
        for i in range(nq):
            s = 0.0
            for j in range(nq):
                s += Hgn[i, j] * dq[j]
            pred[joint_group[i]] += dq[i] * (2.0 * g[i] - s)
        all_done = True
        for gr in range(G):
            if pred[gr] <= rtol * cost[gr] + atol:
                done[gr] = True
            all_done = all_done and done[gr]
        if all_done:
            break
        for i in range(nq):
            if done[joint_group[i]]:
                dq[i] = 0.0
            q_new[i] = min(max(q[i] - dq[i], lo[i]), hi[i])
        _residual(q_new, targetsT, w, ab, originT, kin_i, kin_f, basis, fpoint, axis, anc, r_new, Jr_new, P, Jq, Tw)
        evals += 1
        d_new = q_new - q_prev
        _group_cost(r_new, d_new, row_group, joint_group, G, ls, cost_new)
        for gr in range(G):
            accept[gr] = cost_new[gr] <= cost[gr] and not done[gr]
        for i in range(nq):
            if accept[joint_group[i]]:
                q[i] = q_new[i]
            dprev[i] = q[i] - q_prev[i]
        for m in range(n3):
            if row_group[m] < G and accept[row_group[m]]:
                r[m] = r_new[m]
                for i in range(nq):
                    Jr[i, m] = Jr_new[i, m]
        for gr in range(G):
            big[gr] = 0.0
        for i in range(nq):
            big[joint_group[i]] = max(big[joint_group[i]], abs(dq[i]))
        all_done = True
        for gr in range(G):
            threshold = rtol * cost[gr] + atol
            if accept[gr]:
                if big[gr] < tol or cost[gr] - cost_new[gr] <= threshold:
                    done[gr] = True
                cost[gr] = cost_new[gr]
                mu[gr] = max(mu[gr] * mu_down, mu_min)
            elif not done[gr]:
                mu[gr] = min(mu[gr] * mu_up, 1e6)
            all_done = all_done and done[gr]
        if all_done:
            break
    finite = True
    for i in range(nq):
        q_out[i] = q[i]
        finite = finite and np.isfinite(q[i])
    _kinematics(q, kin_i, kin_f, basis, fpoint, axis, anc, P_out, Jq, Tw, False)
    for t in range(T):
        ka, kb = ab[0, t], ab[1, t]
        s = 0.0
        for a in range(3):
            v = P_out[ka, a] - originT[a, t]
            if kb >= 0:
                v -= P_out[kb, a]
            d = v - targetsT[a, t]
            s += d * d
        err_out[t] = np.sqrt(s)
    return it, cost.sum(), done.all(), evals, finite
