"""Solving a frame with no previous answer from several starts, the best kept finger by finger.

Warm-started solves follow the previous answer; the first frame (or the first after ``reset()``) has none, and
from the neutral pose alone a finger can end in a local minimum at a joint limit (LEAP's large ranges). Each start
is solved independently; the Levenberg-Marquardt solver's joint groups (one per finger for ``vector`` and
``position``) each keep the start that fits that group best, other solvers the start of the lowest total cost.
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


def solve_multistart(
    solver: Solver, targets: np.ndarray, seeds: list[np.ndarray], weights: np.ndarray | None = None
) -> tuple[np.ndarray, SolveStats]:
    """Solve ``targets`` from each of ``seeds`` (smoothness towards the seed itself) and keep the best.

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
    iterations, evals, converged = 0, 0, True
    for seed in seeds:
        solver.reset()
        q, stats = solver.solve(targets, seed, seed, w)
        iterations, evals, converged = iterations + stats.iterations, evals + stats.evaluations, stats.converged
        term_cost = (w * np.linalg.norm(solver.vectors(q) - targets, axis=1)) ** 2
        cost = np.bincount(term_group, term_cost, minlength=n_groups + 1)[:n_groups]
        better = cost < best
        take = better[joint_group]
        best_q[take] = q[take]
        best = np.where(better, cost, best)
    solver.reset()
    return best_q, SolveStats(iterations, float(best.sum()), converged, evals)
