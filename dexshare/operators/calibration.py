"""The ``typical`` operator: failure-mode severity fitted per task to the measured unassisted human baseline.

The target (:data:`TARGET_SUCCESS`) is the success of human teleoperators *without assistance* in the user
study of the shared-autonomy method this SDK implements: 0.48 on pick-and-place, 0.58 on the door, 0.38 on
tool use (the mean of its two groups), and 0.5 for the gripper tasks, which the study did not run. That study
also reports the unassisted operators taking about twice as long as the assisted ones; the fit reports the
episode length it gets, it does not fit it.

How it is fitted (:func:`fit_severity`): the vision noise stays the one calibrated from the real video; one
severity ``s`` per task scales every failure-mode parameter (:func:`~dexshare.operators.skill.at_severity`);
the :class:`~dexshare.operators.human.SimulatedHuman` runs *alone*, through
:class:`~dexshare.blend.IdentityBlender` at γ = 0, on the calibration seeds
``CALIBRATION_SEED_OFFSET + i`` (disjoint from every collection seed and from the evaluation seeds
``1_000_000 + i``), the same seeds at every severity (common random numbers), and ``s`` is found by
bisection on ``log s`` (success falls steeply at small severities), the evaluated severity nearest the target
kept. Nothing here reads an assisted run.

The result is written atomically (:func:`write_calibration`: a temporary file renamed over the committed
:data:`CALIBRATION_PATH`) only after every asked task has been fitted; ``typical`` and ``novice`` read it.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import subprocess
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import (
    CalibrationTargetError,
    ExpertInputError,
    InvalidFieldError,
    UnknownChoiceError,
    UnreachableTargetError,
)
from dexshare.operators.human import SimulatedHuman
from dexshare.operators.skill import CALIBRATION_PATH, MAX_SEVERITY, SkillLevel, at_severity, calibrated_severity
from dexshare.paths import write_json_atomic
from dexshare.stats import wilson_interval

if TYPE_CHECKING:
    from dexshare.operators.base import Operator
    from dexshare.sim.base import Task

__all__ = [
    "CALIBRATION_PATH",
    "CALIBRATION_SEED_OFFSET",
    "PILOTS",
    "TARGET_SUCCESS",
    "Rollouts",
    "SeverityFit",
    "calibrated_severity",
    "fit_severity",
    "make_pilot",
    "run_unassisted",
    "wilson_interval",
    "write_calibration",
]

#: Unassisted human teleoperation success per task (the method's user study; 0.5 for the gripper tasks).
TARGET_SUCCESS: dict[str, float] = {
    "hand_pick_place": 0.48,
    "hand_door": 0.58,
    "hand_hammer": 0.38,
    "gripper_pick_place": 0.5,
    "gripper_drawer": 0.5,
    "gripper_push_cube": 0.5,
}
#: Calibration episode ``i`` uses task seed ``CALIBRATION_SEED_OFFSET + i``: disjoint from collection seeds
#: (``seed + round * 10_000 + i``) and from evaluation seeds (``1_000_000 + i``).
CALIBRATION_SEED_OFFSET = 2_000_000
#: Severity below which the log-bisection does not go (the range's low end, often 0, is evaluated itself).
SEVERITY_FLOOR = 1.0 / 16.0
#: The literature's pilots over the task's scripted expert: ``noisy:<ε>`` (NoisyPilot), ``laggy:<p>`` (LaggyPilot).
PILOTS = ("noisy", "laggy")


@dataclass(frozen=True)
class Rollouts:
    """Unassisted episodes of one operator on one task.

    Attributes:
        episodes: number of seeded episodes; ``wins``: how many succeeded; ``success``: ``wins / episodes``.
        wilson95: the Wilson 95 % interval of ``success``.
        mean_steps: mean control steps per episode (success or horizon); ``success_steps``: mean steps of the
            successful ones (None if none); ``horizon``: the task's horizon [steps].
        seeds: the first and last task seed.
        wall_s: wall time [s].
        left_task: failed episodes ended early because an object left the task's space (the operator's expert
            raised :class:`~dexshare.errors.ExpertInputError` on a finite observation, e.g. a cube knocked off
            the table); counted as failures.

    """

    episodes: int
    wins: int
    success: float
    wilson95: tuple[float, float]
    mean_steps: float
    success_steps: float | None
    horizon: int
    seeds: tuple[int, int]
    wall_s: float
    left_task: int = 0

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (rounded)."""
        d = asdict(self)
        d["success"] = round(self.success, 4)
        d["wilson95"] = [round(v, 4) for v in self.wilson95]
        d["mean_steps"] = round(self.mean_steps, 1)
        d["success_steps"] = None if self.success_steps is None else round(self.success_steps, 1)
        d["seeds"] = list(self.seeds)
        d["wall_s"] = round(self.wall_s, 1)
        return d


def run_unassisted(task: Task, operator: Operator, seeds: Sequence[int]) -> Rollouts:
    """Run ``operator`` alone on ``task``: a_h through :class:`~dexshare.blend.IdentityBlender` at γ = 0.

    An episode in which an object leaves the task (see :attr:`Rollouts.left_task`) ends there as a failure; a
    non-finite observation re-raises.
    """
    from dexshare.blend import IdentityBlender

    if len(seeds) == 0:
        raise InvalidFieldError("seeds", list(seeds), "at least one episode seed")
    blender = IdentityBlender(task.action_size)
    t0 = time.perf_counter()
    wins, steps, win_steps, ended = 0, 0, 0, 0
    for seed in seeds:
        obs, info = task.reset(seed=int(seed))
        operator.reset(int(seed))
        blender.reset()
        n = 0
        while True:
            try:
                out = operator.act(obs, info)
            except ExpertInputError:
                if not np.all(np.isfinite(obs)):
                    raise
                ended += 1  # an object left the task (e.g. knocked off the table): the attempt has failed
                info = {**info, "success": False}
                break
            a_s = np.asarray(blender.blend(out.action, obs, 0.0).action, dtype=np.float64)
            obs, _, terminated, truncated, info = task.step(a_s)
            n += 1
            if terminated or truncated:
                break
        ok = bool(info["success"])
        wins += ok
        steps += n
        win_steps += n if ok else 0
    k = len(seeds)
    return Rollouts(
        episodes=k,
        wins=wins,
        success=wins / k,
        wilson95=wilson_interval(wins, k),
        mean_steps=steps / k,
        success_steps=win_steps / wins if wins else None,
        horizon=int(task.horizon),
        seeds=(int(seeds[0]), int(seeds[-1])),
        wall_s=time.perf_counter() - t0,
        left_task=ended,
    )


def make_pilot(spec: str, task: Task, seed: int = 0) -> Operator:
    """``noisy:<ε>`` or ``laggy:<p>``: the literature's pilot over the task's scripted expert."""
    from dexshare.operators.base import LaggyPilot, NoisyPilot
    from dexshare.operators.expert import ExpertOperator
    from dexshare.sim.bounds import action_bounds

    kind, _, value = spec.partition(":")
    if kind not in PILOTS:
        raise UnknownChoiceError("pilot", spec, tuple(f"{k}:<probability>" for k in PILOTS))
    try:
        prob = float(value)
    except ValueError:
        raise InvalidFieldError("pilot probability", value, "a number in [0, 1] after the colon") from None
    if kind == "noisy":
        low, high = action_bounds(task)
        return NoisyPilot(ExpertOperator(task), prob, low, high, seed=seed)
    return LaggyPilot(ExpertOperator(task), prob, seed=seed)


@dataclass(frozen=True)
class SeverityFit:
    """The fitted severity of one task and the evaluations that found it.

    Attributes:
        task: task name; ``target``: the target success; ``severity``: the chosen severity.
        result: the :class:`Rollouts` at ``severity`` (on the calibration seeds).
        trace: every ``(severity, success)`` evaluated, in order.
        skill: the fitted :class:`SkillLevel`'s parameters.

    """

    task: str
    target: float
    severity: float
    result: Rollouts
    trace: tuple[tuple[float, float], ...]
    skill: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "task": self.task,
            "target": self.target,
            "severity": round(self.severity, 4),
            "result": self.result.to_dict(),
            "trace": [[round(s, 4), round(p, 4)] for s, p in self.trace],
            "skill": self.skill,
        }


def check_target(task_name: str, target: Any) -> float:
    """``target`` as a rate in [0, 1], else :class:`CalibrationTargetError` naming the task."""
    ok = not isinstance(target, bool) and isinstance(target, (int, float)) and math.isfinite(target)
    if not ok or not 0.0 <= float(target) <= 1.0:
        raise CalibrationTargetError(task_name, target)
    return float(target)


def fit_severity(
    task_name: str,
    target: float | None = None,
    *,
    episodes: int = 30,
    max_evals: int = 7,
    severity_range: tuple[float, float] = (0.0, 4.0),
    noise: str | None = "calibrated",
    progress: Any = None,
) -> SeverityFit:
    """The severity at which the unassisted ``SimulatedHuman`` succeeds ``target`` of the time on ``task_name``.

    Args:
        task_name: a registered task.
        target: the success to fit (default :data:`TARGET_SUCCESS`).
        episodes: seeded episodes per evaluated severity (the same seeds each time).
        max_evals: the most severities evaluated, the two ends of ``severity_range`` included.
        severity_range: ``(low, high)`` within [0, MAX_SEVERITY]; success must fall from above the target at
            ``low`` to below it at ``high``.
        noise: the vision noise (``"calibrated"``: from the video).
        progress: called with each ``(severity, Rollouts)`` evaluated, if given.

    Raises :class:`CalibrationTargetError` for a target outside [0, 1] and :class:`UnreachableTargetError` when
    the range's ends do not bracket the target (both name the task), before or after the two end evaluations.

    """
    from dexshare.sim import list_tasks, make

    if task_name not in list_tasks():
        raise UnknownChoiceError("task", task_name, list_tasks())
    target = check_target(task_name, TARGET_SUCCESS.get(task_name, 0.5) if target is None else target)
    lo, hi = (float(v) for v in severity_range)
    if not 0.0 <= lo < hi <= MAX_SEVERITY:
        raise InvalidFieldError("severity_range", severity_range, f"0 <= low < high <= {MAX_SEVERITY:g}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InvalidFieldError("episodes", episodes, "an integer >= 1")
    if isinstance(max_evals, bool) or not isinstance(max_evals, int) or max_evals < 2:
        raise InvalidFieldError("max_evals", max_evals, "an integer >= 2 (the two ends of the range)")
    seeds = [CALIBRATION_SEED_OFFSET + i for i in range(episodes)]
    task = make(task_name)
    results: dict[float, Rollouts] = {}

    def success(s: float) -> float:
        op = SimulatedHuman(task, at_severity(s, "typical"), noise=noise, seed=0)
        results[s] = run_unassisted(task, op, seeds)
        if progress is not None:
            progress(s, results[s])
        return results[s].success

    try:
        tol = 0.5 / episodes  # the rate hits the target to within one episode's resolution
        f_lo, f_hi = success(lo) - target, success(hi) - target
        if f_lo < -tol or f_hi > tol:  # success falls with severity: the ends must straddle the target
            raise UnreachableTargetError(task_name, target, (lo, f_lo + target), (hi, f_hi + target))
        a, b = lo, hi  # success(a) >= target >= success(b)
        for _ in range(max_evals - 2):
            if min(abs(results[a].success - target), abs(results[b].success - target)) <= tol:
                break
            m = math.sqrt(max(a, SEVERITY_FLOOR) * b)  # bisection on the log of the severity
            if not a < m < b:
                break
            if success(m) >= target:
                a = m
            else:
                b = m
    finally:
        task.close()
    best = min(results, key=lambda s: (abs(results[s].success - target), s))
    trace = tuple((s, r.success) for s, r in results.items())
    skill: SkillLevel = at_severity(best, "typical")
    return SeverityFit(task_name, target, best, results[best], trace, asdict(skill))


def _git_head() -> str:
    """``git rev-parse HEAD`` of the checkout this module is in, or ``"unknown"`` outside one."""
    proc = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, check=False
    )
    return proc.stdout.strip() if proc.returncode == 0 and proc.stdout.strip() else "unknown"


def write_calibration(
    fits: Sequence[SeverityFit],
    path: Path | None = None,
    command: str = "",
    *,
    commit: str | None = None,
    date: str | None = None,
) -> Path:
    """Write ``fits`` into the calibration file atomically (the other tasks' entries kept); returns the path.

    Each task's entry records the fit, the command that made it, the commit (default: ``git rev-parse HEAD``)
    and the UTC date (default: now), and ``seed_offset``, the first seed its episodes actually ran on. The new
    file is written in full to a temporary file beside the target and renamed over it, so a reader sees the old
    file or the new one, never a part.
    """
    out = CALIBRATION_PATH if path is None else Path(path)
    data: dict[str, Any] = {"tasks": {}}
    if out.exists():
        data = json.loads(out.read_text())
    commit = _git_head() if commit is None else commit
    date = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ") if date is None else date
    for fit in fits:
        entry = fit.to_dict()
        entry["seed_offset"] = int(fit.result.seeds[0])
        entry["command"] = command
        entry["commit"] = commit
        entry["date"] = date
        data["tasks"][fit.task] = entry
    data["method"] = (
        "severity s scales every SkillLevel failure-mode parameter (at_severity); the SimulatedHuman runs "
        "alone (IdentityBlender, gamma = 0) with the video-calibrated vision noise on seeds seed_offset + i; "
        "s by bisection on log s between the range's ends, the same seeds at every s; the evaluated s nearest "
        "the target kept"
    )
    return write_json_atomic(out, data, indent=2, sort_keys=True)
