"""Solving a frame with no previous answer from several starts, the best kept finger by finger.

Warm-started solves follow the previous answer; the first frame (or the first after ``reset()``) has none, and
from the neutral pose alone a finger can end in a local minimum at a joint limit (LEAP's large ranges). Each start
is solved independently; the Levenberg-Marquardt solver's joint groups (one per finger for ``vector`` and
``position``) each keep the start that fits that group best, other solvers the start of the lowest total cost.

The even fractions move all joints of a finger together along the diagonal of its joint box; a finger whose
best fit still misses a term by more than a tolerance (another branch of its inverse kinematics, or a joint held
at a limit) is given more starts (:func:`restart_seeds`, a low-discrepancy sequence over the whole box) until
every finger is within it or they run out.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dexshare.errors import RetargetError
from dexshare.retarget.solver import SolveStats

if TYPE_CHECKING:
    from dexshare.retarget.solver import Solver


def fresh_seeds(lower: np.ndarray, upper: np.ndarray, q_neutral: np.ndarray, n: int) -> list[np.ndarray]:
    """The neutral pose, then the joint ranges at ``k / (n + 1)``, k = 1..n."""
    return [q_neutral, *(lower + (k / (n + 1)) * (upper - lower) for k in range(1, n + 1))]


def restart_seeds(lower: np.ndarray, upper: np.ndarray, n: int) -> list[np.ndarray]:
    """``n`` joint vectors spread over the box ``[lower, upper]`` (Roberts' R_d sequence).

    Point ``k`` is ``lower + frac(0.5 + k alpha) (upper - lower)``, ``alpha_j = phi^-(j+1)`` with ``phi`` the
    generalised golden ratio of the dimension. Deterministic, and even in every joint and every subset of joints
    (a finger's), unlike the box's diagonal.
    """
    d = int(lower.shape[0])
    phi = 2.0
    for _ in range(64):  # the positive root of x^(d+1) = x + 1 (fixed point, converges from 2)
        phi = (1.0 + phi) ** (1.0 / (d + 1))
    alpha = (1.0 / phi) ** np.arange(1, d + 1) % 1.0
    return [lower + ((0.5 + k * alpha) % 1.0) * (upper - lower) for k in range(1, n + 1)]


def solve_multistart(
    solver: Solver,
    targets: np.ndarray,
    seeds: list[np.ndarray],
    weights: np.ndarray | None = None,
    *,
    more_seeds: list[np.ndarray] | tuple[np.ndarray, ...] = (),
    accept_error_m: float = np.inf,
) -> tuple[np.ndarray, SolveStats]:
    """Solve ``targets`` from each of ``seeds`` (smoothness towards the seed itself) and keep the best.

    Then, while a group's best fit leaves one of its terms farther than ``accept_error_m`` [m] from its target,
    the next of ``more_seeds`` is solved the same way; it replaces only such a group, where its fit has both a
    lower cost and a smaller largest term error.
    The stats' iterations and evaluations add up over the starts; the solver's carried state (damping) is reset.

    Raises:
        RetargetError: ``seeds`` is empty.

    """
    if not seeds:
        raise RetargetError("solve_multistart: no seeds given; valid: one start at least")
    w = solver.terms.weights if weights is None else np.asarray(weights, dtype=float)
    joint_group = getattr(solver, "_joint_group", None)
    n_groups = int(getattr(solver, "_n_groups", 1))
    row_group = getattr(solver, "_row_group", None)
    term_group = row_group[: solver.terms.n] if row_group is not None else np.zeros(solver.terms.n, dtype=int)
    if joint_group is None:
        joint_group = np.zeros(solver.robot.nq, dtype=int)
    best_q = np.asarray(seeds[0], dtype=float).copy()
    best = np.full(n_groups, np.inf)
    worst = np.full(n_groups + 1, np.inf)  # each group's largest term error at its best fit [m]
    iterations, evals, converged = 0, 0, True
    starts = [(seed, False) for seed in seeds]
    extra = list(more_seeds)
    while starts:
        seed, restart = starts.pop(0)
        solver.reset()
        q, stats = solver.solve(targets, seed, seed, w)
        iterations, evals, converged = iterations + stats.iterations, evals + stats.evaluations, stats.converged
        error = np.linalg.norm(solver.vectors(q) - targets, axis=1)
        cost = np.bincount(term_group, (w * error) ** 2, minlength=n_groups + 1)[:n_groups]
        group_worst = np.zeros(n_groups + 1)
        np.maximum.at(group_worst, term_group, error)
        better = cost < best
        if restart:  # a restart only replaces a group that still misses, with a fit that misses by less
            better &= (worst[:n_groups] > accept_error_m) & (group_worst[:n_groups] < worst[:n_groups])
        best_q[better[joint_group]] = q[better[joint_group]]
        best = np.where(better, cost, best)
        worst[:n_groups] = np.where(better, group_worst[:n_groups], worst[:n_groups])
        if not starts and extra and np.any(worst[:n_groups] > accept_error_m):
            starts.append((extra.pop(0), True))
    solver.reset()
    return best_q, SolveStats(iterations, float(best.sum()), converged, evals)
