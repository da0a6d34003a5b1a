"""Dexterous-hand retargeters: ``vector``, ``position`` and ``dexpilot`` costs on the robot's keypoint frames.

The correspondences come from ``robot.yaml`` (``keypoints``: robot frame -> MediaPipe index; ``scaling``;
``human_frame_rpy`` -> ``R_palm_human``). A human vector ``h`` (canonical wrist frame) becomes the robot target
``s * R_palm_human @ h`` in the palm frame. Each robot keypoint frame belongs to a finger (by its MediaPipe
index); the finger's *base* is the origin of the first joint of the robot's chain to that frame and, on the
human, the finger's first keypoint (thumb CMC, finger MCPs).

- ``vector``: for every robot keypoint frame, the vector from its finger's base to it matches the human
  vector from the finger's base keypoint. Independent of the palm's proportions; one 4-DoF chain per finger.
- ``position``: every robot keypoint frame matches the human keypoint's position in the palm, mapped through
  one constant offset (the mean mismatch of the finger bases of the ``human_hand`` model and the robot).
- ``dexpilot`` (Handa et al., 2020): the vector terms plus the vectors between fingertips (thumb to each
  finger, and between the other fingers); a thumb-finger pair whose human tips come closer than
  ``pinch_on_m`` is *projected* to a pinch (target distance ``pinch_distance_m``, weight ``pinch_weight``)
  until they separate beyond ``pinch_off_m`` (hysteresis).

Each method is a :class:`~dexshare.retarget.objectives.HandObjective` in
:data:`~dexshare.retarget.objectives.HAND_OBJECTIVES`; :class:`HandRetargeter` builds the correspondence, asks the
method for its terms and solves them with the configured solver, the same way for every method.
"""

from __future__ import annotations

import functools
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import RetargetError
from dexshare.hand.keypoints import FINGER_KEYPOINTS, KEYPOINT_FINGER, HandKeypoints
from dexshare.retarget.base import RetargetConfig, Retargeter, RetargetResult
from dexshare.retarget.multistart import fresh_seeds, restart_seeds, solve_multistart
from dexshare.retarget.objectives import HAND_OBJECTIVES, HandCorrespondence, KeypointFrame
from dexshare.retarget.solver import Terms, make_solver

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel


@functools.lru_cache(maxsize=1)
def _human_model_keypoints() -> np.ndarray:
    """The ``human_hand`` model's keypoints at its neutral pose (canonical wrist frame, right hand), (21, 3)."""
    from dexshare.robot import load_robot

    hand = load_robot("human_hand")
    kp = np.zeros((21, 3))
    frames = list(hand.config.keypoints)
    kp[[hand.config.keypoints[f] for f in frames]] = hand.frame_positions(hand.neutral(), frames)
    kp.flags.writeable = False
    return kp


def _chain_base_joint(robot: RobotModel, frame: str) -> int | None:
    """The pinocchio id of the first movable joint on the chain from the root to ``frame`` (None if none)."""
    model = robot.model
    jid = model.frames[robot._frame_ids[frame]].parentJoint
    chain = []
    while jid > 0:
        chain.append(jid)
        jid = model.parents[jid]
    return chain[-1] if chain else None


def hand_correspondence(robot: RobotModel, scaling: float) -> HandCorrespondence:
    """The correspondence of a hand robot's moving keypoint frames with the human keypoints (``robot.yaml``).

    A keypoint frame counts if it belongs to a finger (by its MediaPipe index), moves with the joints (over a few
    random in-limit configurations) and has a movable joint on its chain.

    Raises:
        RetargetError: no keypoint frame of ``robot.yaml`` moves with the joints.

    """
    import pinocchio as pin

    R = robot.R_palm_human
    q_n = robot.neutral()
    robot.fk(q_n)
    rng = np.random.default_rng(0)
    samples = [robot.frame_positions(robot.random_q(rng), list(robot.config.keypoints)) for _ in range(4)]
    moving = np.ptp(np.stack(samples), axis=0).max(axis=1) > 1e-9
    pin.forwardKinematics(robot.model, robot.data, robot.full_q(q_n))
    human0 = _human_model_keypoints()
    entries = []
    for (frame, idx), mov in zip(robot.config.keypoints.items(), moving, strict=True):
        finger = KEYPOINT_FINGER.get(idx)
        if finger is None or not mov:
            continue
        base_joint = _chain_base_joint(robot, frame)
        if base_joint is None:
            continue
        p_base = np.array(robot.data.oMi[base_joint].translation)
        entries.append(KeypointFrame(frame, idx, finger, FINGER_KEYPOINTS[finger][0], p_base))
    if not entries:
        raise RetargetError(f"robot {robot.name!r}: no keypoint frame of robot.yaml moves with the joints")
    # offset = mean(robot base - s R human-model base) over the fingers.
    bases = {e.finger: (e.p_base, human0[e.base_keypoint]) for e in entries}
    offset = np.mean([pr - scaling * R @ ph for pr, ph in bases.values()], axis=0)
    frames = tuple(dict.fromkeys(e.frame for e in entries))
    # The round-trip keypoints start from the model of the robot's side: a left robot's are a left hand (mirrored).
    human_side = human0 * np.array([1.0, -1.0, 1.0]) if robot.side == "left" else human0
    return HandCorrespondence(robot.name, tuple(entries), frames, scaling, R, offset, human_side)


def keypoints_in_robot(correspondence: HandCorrespondence, kp: np.ndarray) -> np.ndarray:
    """Human keypoints (21, 3) (canonical wrist frame) placed where the retargeter aims them: robot root frame [m].

    Each finger the robot has is drawn from the robot's finger base: ``p_base + s R (h_k - h_base)`` (what the
    ``vector`` method matches); the wrist and the fingers the robot lacks go through the ``position`` mapping
    ``s R h + offset``. The overlay of the keypoint skeleton on a hand (``dexshare.viz``) uses it.
    """
    c = correspondence
    kp = np.asarray(kp, dtype=float)
    sR = c.scaling * c.R_palm_human
    out = kp @ sR.T + c.offset
    for finger, entry in {e.finger: e for e in c.entries}.items():
        idx = list(FINGER_KEYPOINTS[finger])
        out[idx] = entry.p_base + (kp[idx] - kp[entry.base_keypoint]) @ sR.T
    return out


class HandRetargeter(Retargeter):
    """Retargeter for a dexterous hand: any method of :data:`~dexshare.retarget.objectives.HAND_OBJECTIVES`.

    Attributes:
        objective: the method's :class:`~dexshare.retarget.objectives.HandObjective`.
        correspondence: the robot-human keypoint correspondence the method's terms are built on.
        terms: the solver's terms (one per objective term, in its order).
        target_names: the terms' names (``RetargetResult.targets``).

    Raises:
        UnknownRetargetMethodError: ``config.method`` is not a registered hand method (lists them).
        RetargetError: the robot is not a hand, or the method cannot be built for it.

    """

    def __init__(self, robot: RobotModel, config: RetargetConfig) -> None:
        objective_cls = HAND_OBJECTIVES.get(config.method)
        if robot.kind != "hand":
            raise RetargetError(f"robot {robot.name!r} is a {robot.kind}, not a hand; valid: a robot of kind hand")
        super().__init__(robot, config)
        self.R = robot.R_palm_human
        self.correspondence = hand_correspondence(robot, self.scaling)
        self.objective = objective_cls(self.correspondence, config)
        terms = self.objective.terms
        frames = list(self.correspondence.frames)
        collision = []
        if config.self_collision:
            tip_frames = [frames.index(e.frame) for e in self.correspondence.tips.values()]
            collision = [(i, j) for k, i in enumerate(tip_frames) for j in tip_frames[k + 1 :]]
        self.terms = Terms(
            frames,
            np.array([t.a for t in terms]),
            np.array([t.b for t in terms]),
            np.array([t.origin for t in terms]),
            np.array([t.weight for t in terms]),
            collision,
        )
        self.target_names = tuple(t.name for t in terms)
        self._plus = np.array([t.plus for t in terms])
        self._minus = np.array([t.minus for t in terms])
        # targets(): h[plus] - h[minus] (or h[plus] alone) as one (T, 21) matrix of +1 / -1, built once: one
        # product per frame instead of two gathers, a mask and a difference (the same numbers: the products by
        # 0 and +-1 are exact).
        self._select = np.zeros((len(terms), 21))
        self._select[np.arange(len(terms)), self._plus] = 1.0
        has_minus = np.flatnonzero(self._minus >= 0)
        self._select[has_minus, self._minus[has_minus]] -= 1.0
        self._sRT = np.ascontiguousarray(self.scaling * self.R.T)
        sc = config.solver_config
        if config.self_collision and sc.collision_weight == 0:
            sc = replace(sc, collision_weight=1.0)
        self.solver = make_solver(config.solver, robot, self.terms, sc)
        self._restart_seeds = restart_seeds(robot.lower, robot.upper, config.fresh_restarts)  # built once
        self._fresh = True

    @property
    def pinching(self) -> np.ndarray:
        """DexPilot: (n,) whether each thumb pair is pinching (writable in place); empty for the other methods."""
        state = getattr(self.objective, "pinching", None)
        return state if isinstance(state, np.ndarray) else np.zeros(0, dtype=bool)

    # ------------------------------------------------------------------------------------------ targets
    def targets(self, kp: HandKeypoints) -> np.ndarray:
        """The robot target vectors (T, 3) [m] (palm frame) of canonical keypoints, before any adjustment."""
        return (self._select @ kp.positions) @ self._sRT

    def human_keypoints_for(self, q: np.ndarray) -> np.ndarray:
        """Human keypoints (21, 3) whose targets the robot reaches exactly at ``q`` (round-trip tests).

        The inverse of the keypoint mapping (the method's
        :meth:`~dexshare.retarget.objectives.HandObjective.human_keypoints`): the ``human_hand`` model's neutral
        keypoints, with every keypoint that has a robot frame replaced by the robot frame mapped back to the human
        side. A DexPilot pair whose tips come within ``pinch_on_m`` is still projected to a pinch, by design, and
        is then not reached exactly.
        """
        return self.objective.human_keypoints(self.solver.points(self.robot.check_q(q)))

    def fingertip_positions(self, q: np.ndarray) -> np.ndarray:
        """The robot's fingertip positions (n_fingers, 3) [m] in its root frame."""
        return self.robot.frame_positions(q, list(self.robot.config.fingertips.values()))

    # ------------------------------------------------------------------------------------------ solve
    def _retarget(self, kp: HandKeypoints) -> RetargetResult:
        info: dict[str, Any] = {"method": self.method, "solver": self.config.solver}
        targets, weights = self.objective.adjust(kp, self.targets(kp), self.terms.weights, info)
        q_prev = self.q
        if self._fresh and (self.config.fresh_starts > 0 or self.config.fresh_restarts > 0):  # several starts
            cfg, lo, hi = self.config, self.robot.lower, self.robot.upper
            seeds = fresh_seeds(lo, hi, q_prev, cfg.fresh_starts)
            more = self._restart_seeds[: cfg.fresh_restarts]
            q, stats = solve_multistart(
                self.solver, targets, seeds, weights, more_seeds=more, accept_error_m=cfg.restart_error_m
            )
        else:
            q, stats = self.solver.solve(targets, q_prev, q_prev, weights)
        self._fresh = False
        self.q = q
        error = self.solver.errors(q, targets)
        info.update(iterations=stats.iterations, converged=stats.converged, cost=stats.cost)
        if kp.info.get("degenerate_frame"):
            info["degenerate_frame"] = True
        delta, winfo = self.wrist.step(kp.T_ref_wrist)
        info.update(winfo)
        return self._result(q, error, self.target_names, delta, info)

    def reset(self, q: np.ndarray | None = None) -> None:
        """Forget the previous frame (warm start, smoothness, method state, wrist pose, solver damping)."""
        super().reset(q)
        self.objective.reset()
        self.solver.reset()
        self._fresh = q is None  # a given q is a warm start: solve from it alone
