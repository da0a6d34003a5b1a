"""Scripted experts that are policies of the observation: each step they decide from ``obs`` alone.

A :class:`ReactiveExpert` parses ``obs`` by its task's layout (:class:`Scene`: named segments, the observed
wrist pose), checks it is a state of the task (finite, objects inside the task's workspace box, else
:class:`~dexshare.errors.ExpertInputError`) and asks its task's rule, :meth:`ReactiveExpert.decide`, for a
:class:`Decision`: a goal wrist pose and a finger command. What the expert is doing (holding the object, above
the target, ...) is read from the scene each step: finger closure, the object's pose relative to the observed
wrist, heights and distances, judged with person-scale tolerances (about 1-2 cm, 0.1 rad). Nothing is planned
at reset and no counter gates a phase, so the same observation always gives the same action, and the expert
carries on from any state it is put in (it re-grasps after a drop, re-approaches after a bump).

The move is measured from the *observed* wrist pose: ``dp = gain (goal_p - wrist_p)`` and
``dr = gain log(R_goal R^T)``, each limited to ``speed`` x the action bounds, so its actions always lie within
bounds. Because the command integrates these moves, the wrist reaches the goal even when a load or a contact
holds it off the command; ``gain`` < 1 keeps the wrist, which lags its command, from overshooting the goal.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any

import numpy as np

from dexshare.errors import ExpertInputError, InvalidFieldError
from dexshare.sim.base import Expert, TaskSpec
from dexshare.sim.rotations import quat_to_mat, rot_z, so3_log


@dataclass(frozen=True)
class Decision:
    """What a reactive expert does this step.

    Attributes:
        phase: what it is doing (``Expert.phase``), a label only: it never feeds back into a decision.
        p: (3,) goal wrist position in the world [m].
        R: (3, 3) goal wrist orientation in the world.
        fingers: finger command (hand: 16 joint targets [rad]; gripper: width (1,) [m]).
        speed: fraction of the action bounds the move may use.

    """

    phase: str
    p: np.ndarray
    R: np.ndarray
    fingers: np.ndarray
    speed: float = 0.9


class Scene:
    """An observation parsed by its task's layout: ``scene["cube_pos"]``, ``scene.p``, ``scene.R``.

    Attributes:
        p: (3,) observed wrist position [m]; ``R``: (3, 3) observed wrist orientation (from ``wrist_quat``).
        fingers: observed finger joints (hand: 16 angles [rad]; gripper: width (1,) [m]).

    """

    def __init__(self, obs: np.ndarray, spec: TaskSpec) -> None:
        self._seg: dict[str, np.ndarray] = {}
        at = 0
        for name, size in spec.obs_layout:
            self._seg[name] = obs[at : at + size]
            at += size
        self.p = self._seg["wrist_pos"].copy()
        self.R = quat_to_mat(self._seg["wrist_quat"])
        self.fingers = self._seg.get("finger_q", self._seg.get("gripper_width", np.zeros(0))).copy()

    def __getitem__(self, name: str) -> np.ndarray:
        return self._seg[name].copy()

    def scalar(self, name: str) -> float:
        """A size-1 segment as a float."""
        return float(self._seg[name][0])


class ReactiveExpert(Expert):
    """Base of the scene-reactive experts: parse and check ``obs``, :meth:`decide`, move from the observed pose.

    Args:
        spec: the task's :class:`TaskSpec` (its ``obs_layout``, ``max_dp``, ``max_dr``).
        workspace: ``(low, high)`` box [m] that every tracked point named in ``points`` must lie in.
        points: the ``obs`` segments that are world positions of objects or fixtures (checked against
            ``workspace``).
        gain: fraction of the remaining error moved per step (before the speed limit), in (0, 1].

    ``act(obs, info=None)`` reads ``obs`` only; ``info`` is accepted for the :class:`Expert` interface and ignored.
    The expert keeps no state between calls: :meth:`reset` does nothing, and ``phase`` only reports the last
    decision.

    """

    def __init__(
        self,
        spec: TaskSpec,
        workspace: tuple[tuple[float, float, float], tuple[float, float, float]],
        points: tuple[str, ...],
        gain: float = 0.6,
    ) -> None:
        if not (isinstance(gain, (int, float)) and 0.0 < gain <= 1.0):
            raise InvalidFieldError("gain", gain, "a fraction in (0, 1]")
        self.gain = float(gain)
        self.spec = spec
        self.max_dp = float(spec.max_dp)
        self.max_dr = float(spec.max_dr)
        self.ws_lo = np.asarray(workspace[0], dtype=float)
        self.ws_hi = np.asarray(workspace[1], dtype=float)
        self.points = points
        self.phase = "idle"

    def reset(self) -> None:
        """Nothing to forget: the expert decides from each observation alone."""
        self.phase = "idle"

    def scene(self, obs: Any) -> Scene:
        """``obs`` parsed and checked; raises :class:`ExpertInputError` for a state outside the task."""
        try:
            o = np.asarray(obs, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ExpertInputError(self.spec.name, f"obs must be numbers, got {type(obs).__name__}") from None
        layout = ", ".join(f"{n} ({k})" for n, k in self.spec.obs_layout)
        if o.shape != (self.spec.obs_size,):
            raise ExpertInputError(
                self.spec.name, f"obs of shape {o.shape}; expected ({self.spec.obs_size},) = [{layout}]"
            )
        bad = [n for n, k in self.spec.obs_layout if not np.all(np.isfinite(_segment(o, self.spec, n)))]
        if bad:
            raise ExpertInputError(
                self.spec.name, f"non-finite values in {bad}; every segment of [{layout}] must be finite"
            )
        q = _segment(o, self.spec, "wrist_quat")
        if abs(float(np.linalg.norm(q)) - 1.0) > 0.05:
            raise ExpertInputError(self.spec.name, f"wrist_quat {q.round(3).tolist()} is not a unit quaternion")
        lo, hi = self.ws_lo, self.ws_hi
        for name in self.points:
            x = _segment(o, self.spec, name)
            if np.any(x < lo) or np.any(x > hi):
                raise ExpertInputError(
                    self.spec.name,
                    f"{name} = {x.round(3).tolist()} is outside the task's workspace box "
                    f"[{lo.tolist()}, {hi.tolist()}] [m]; valid: every point of {list(self.points)} inside it",
                )
        return Scene(o, self.spec)

    @abc.abstractmethod
    def decide(self, s: Scene) -> Decision:
        """The task's rule: the scene -> what to do now."""

    def act(self, obs: Any, info: dict[str, Any] | None = None, T_world_wrist: np.ndarray | None = None) -> np.ndarray:
        """The next action (float64, the task's action size) from ``obs`` alone.

        ``T_world_wrist`` (4, 4), optional: the wrist pose the move is measured from instead of ``obs``'s (an
        operator that accounts for its own motions still in flight decides from the scene it sees but moves
        from where it expects the wrist to be). What to do is always decided from ``obs``.
        """
        s = self.scene(obs)
        d = self.decide(s)
        self.phase = d.phase
        p, R = s.p, s.R
        if T_world_wrist is not None:
            T = np.asarray(T_world_wrist, dtype=float)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise ExpertInputError(self.spec.name, f"T_world_wrist must be a finite (4, 4) pose, got {T.shape}")
            p, R = T[:3, 3], T[:3, :3]
        dp = _limit_norm(self.gain * (np.asarray(d.p, dtype=float) - p), d.speed * self.max_dp)
        dr = _limit_norm(self.gain * so3_log(np.asarray(d.R, dtype=float) @ R.T), d.speed * self.max_dr)
        return np.concatenate([dp, dr, np.asarray(d.fingers, dtype=float).reshape(-1)])


def _segment(o: np.ndarray, spec: TaskSpec, name: str) -> np.ndarray:
    at = 0
    for n, k in spec.obs_layout:
        if n == name:
            return o[at : at + k]
        at += k
    raise KeyError(name)


def _limit_norm(v: np.ndarray, bound: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v * (bound / n) if n > bound else v.copy()


def rot_error(R_goal: np.ndarray, R: np.ndarray) -> float:
    """Angle [rad] between two orientations."""
    return float(np.linalg.norm(so3_log(R_goal @ R.T)))


def yaw_only(R_goal: np.ndarray, R: np.ndarray, axis: int) -> np.ndarray:
    """``R`` turned about the world z axis so that its ``axis`` column has ``R_goal``'s heading; tilt is kept.

    A goal for contact phases: the heading is corrected, the tilt a contact imposes on the compliant wrist is
    not fought (fighting it would wind the command up against the contact).
    """
    want = float(np.arctan2(R_goal[1, axis], R_goal[0, axis]))
    have = float(np.arctan2(R[1, axis], R[0, axis]))
    return rot_z((want - have + np.pi) % (2 * np.pi) - np.pi) @ R


def nearest_yaw(target: float, current: float, period: float) -> float:
    """The yaw ``target + k * period`` nearest to ``current`` [rad] (symmetric grasps: a cube's faces, two fingers)."""
    return float(current + (target - current + period / 2) % period - period / 2)


def up_face_yaw(R_obj: np.ndarray) -> float:
    """Heading [rad] of a box's horizontal face normal: of the body axes, the most horizontal one not vertical.

    For a box resting on any face this is the yaw of one of its side faces (defined modulo pi/2).
    """
    up = int(np.argmax(np.abs(R_obj[2, :])))
    k = (up + 1) % 3
    axis = R_obj[:, k]
    return float(np.arctan2(axis[1], axis[0]))


def closure(q: np.ndarray, q_open: np.ndarray, q_closed: np.ndarray) -> float:
    """Finger closure: the joints ``q`` projected on the segment ``q_open -> q_closed`` (0 open, 1 closed)."""
    seg = np.asarray(q_closed, dtype=float) - np.asarray(q_open, dtype=float)
    return float((np.asarray(q, dtype=float) - q_open) @ seg / (seg @ seg))


def random_steps(task: Any, n: int, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any], bool]:
    """Apply ``n`` random in-bound actions to a reset ``task`` (a perturbed start); returns ``(obs, info, done)``.

    Each action is uniform in :func:`~dexshare.sim.bounds.action_bounds` (``dp`` per axis within ``max_dp``,
    ``dr`` per axis within ``max_dr / sqrt(3)``, finger targets within their limits). ``done`` says the episode
    ended (success or horizon) on the way.
    """
    from dexshare.sim.bounds import action_bounds

    lo, hi = action_bounds(task)
    obs: np.ndarray | None = None
    info: dict[str, Any] = {}
    for _ in range(n):
        a = rng.uniform(lo, hi)
        obs, _, terminated, truncated, info = task.step(a)
        if terminated or truncated:
            return obs, info, True
    if obs is None:
        raise ExpertInputError(task.name, f"random_steps needs n >= 1 steps, got {n}")
    return obs, info, False


def with_wrist(obs: Any, spec: TaskSpec, p: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
    """``obs`` as it would read with the wrist at ``p`` (and ``R``, if given).

    ``wrist_pos``, ``wrist_quat`` and every ``<point>_from_wrist`` segment (point - wrist) are replaced; the rest
    (objects, fingers) is unchanged.

    What an operator perceives when it sees the scene but misjudges where the robot's wrist is (a perceptual
    offset). A wrist position equal to the observed one leaves ``obs`` bit-for-bit unchanged.
    """
    o = np.array(obs, dtype=np.float64).reshape(-1)
    if o.shape != (spec.obs_size,):
        raise ExpertInputError(spec.name, f"obs of shape {o.shape}; expected ({spec.obs_size},)")
    at: dict[str, slice] = {}
    i = 0
    for name, size in spec.obs_layout:
        at[name] = slice(i, i + size)
        i += size
    out = np.array(obs, dtype=np.float32).reshape(-1)
    p = np.asarray(p, dtype=np.float64)
    if R is not None:
        from dexshare.sim.rotations import mat_to_quat

        out[at["wrist_quat"]] = mat_to_quat(np.asarray(R, dtype=np.float64))
    if np.array_equal(p.astype(np.float32), out[at["wrist_pos"]]):
        return out
    out[at["wrist_pos"]] = p
    for name in at:
        point = name[: -len("_from_wrist")]
        if name.endswith("_from_wrist") and point in at:
            out[at[name]] = o[at[point]] - p
    return out
