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
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import RetargetError
from dexshare.hand.keypoints import FINGER_KEYPOINTS, KEYPOINT_FINGER, HandKeypoints
from dexshare.retarget.base import RetargetConfig, Retargeter, RetargetResult
from dexshare.retarget.solver import Terms, make_solver

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

HAND_METHODS = ("vector", "position", "dexpilot")
_TIP_IDX = {4, 8, 12, 16, 20}


@functools.lru_cache(maxsize=1)
def _human_model_keypoints() -> np.ndarray:
    """The ``human_hand`` model's keypoints at its neutral pose (canonical wrist frame, right hand), (21, 3)."""
    from dexshare.robot import load_robot

    hand = load_robot("human_hand")
    kp = np.zeros((21, 3))
    frames = list(hand.config.keypoints)
    kp[[hand.config.keypoints[f] for f in frames]] = hand.frame_positions(hand.neutral(), frames)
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


class HandRetargeter(Retargeter):
    """Retargeter for a dexterous hand (``vector``, ``position`` or ``dexpilot``; see the module docstring)."""

    def __init__(self, robot: RobotModel, config: RetargetConfig) -> None:
        if config.method not in HAND_METHODS:
            raise RetargetError(f"method {config.method!r} is not a hand method; valid choices: {HAND_METHODS}")
        if robot.kind != "hand":
            raise RetargetError(f"robot {robot.name!r} is a {robot.kind}, not a hand; valid: a robot of kind hand")
        super().__init__(robot, config)
        import pinocchio as pin

        self.R = robot.R_palm_human
        q_n = robot.neutral()
        robot.fk(q_n)
        rng = np.random.default_rng(0)
        samples = [robot.frame_positions(robot.random_q(rng), list(robot.config.keypoints)) for _ in range(4)]
        moving = np.ptp(np.stack(samples), axis=0).max(axis=1) > 1e-9
        pin.forwardKinematics(robot.model, robot.data, robot.full_q(q_n))
        human0 = _human_model_keypoints()
        # One entry per moving robot keypoint frame: (frame, human index, finger, human base index, robot base).
        entries = []
        for (frame, idx), mov in zip(robot.config.keypoints.items(), moving, strict=True):
            finger = KEYPOINT_FINGER.get(idx)
            if finger is None or not mov:
                continue
            base_joint = _chain_base_joint(robot, frame)
            if base_joint is None:
                continue
            p_base = np.array(robot.data.oMi[base_joint].translation)
            entries.append((frame, idx, finger, FINGER_KEYPOINTS[finger][0], p_base))
        if not entries:
            raise RetargetError(f"robot {robot.name!r}: no keypoint frame of robot.yaml moves with the joints")
        self.entries = entries
        frames = list(dict.fromkeys(e[0] for e in entries))
        s, R = self.scaling, self.R
        # position method: offset = mean(robot base - s R human-model base) over the fingers.
        bases = {e[2]: (e[4], human0[e[3]]) for e in entries}
        self.offset = np.mean([pr - s * R @ ph for pr, ph in bases.values()], axis=0)
        a, b, origin, weights, names = [], [], [], [], []
        # Human-side description of each term: (plus index, minus index or -1 for the constant part).
        self._human_terms: list[tuple[int, int]] = []
        for frame, idx, _finger, hbase, p_base in entries:
            a.append(frames.index(frame))
            b.append(-1)
            if config.method == "position":
                origin.append(self.offset)
                self._human_terms.append((idx, -1))
                names.append(frame)
            else:
                origin.append(p_base)
                self._human_terms.append((idx, hbase))
                names.append(f"{frame}-base")
            weights.append(1.0 if idx in _TIP_IDX else 0.5)
        self._pairs: list[tuple[str, str]] = []
        tips = {KEYPOINT_FINGER[idx]: (frame, idx) for frame, idx, *_ in entries if idx in _TIP_IDX}
        if config.method == "dexpilot":
            if "thumb" not in tips or len(tips) < 2:
                raise RetargetError(f"robot {robot.name!r}: dexpilot needs a thumb tip and another fingertip")
            others = [f for f in ("index", "middle", "ring", "pinky") if f in tips]
            pairs = [("thumb", f) for f in others] + [(f1, f2) for i, f1 in enumerate(others) for f2 in others[i + 1 :]]
            for f1, f2 in pairs:
                a.append(frames.index(tips[f2][0]))
                b.append(frames.index(tips[f1][0]))
                origin.append(np.zeros(3))
                self._human_terms.append((tips[f2][1], tips[f1][1]))
                weights.append(1.0)
                names.append(f"{tips[f2][0]}-{tips[f1][0]}")
                self._pairs.append((f1, f2))
        collision = []
        if config.self_collision:
            tip_frames = [frames.index(fr) for fr, _ in tips.values()]
            collision = [(i, j) for k, i in enumerate(tip_frames) for j in tip_frames[k + 1 :]]
        self.terms = Terms(frames, np.array(a), np.array(b), np.array(origin), np.array(weights), collision)
        self.target_names = tuple(names)
        self._plus = np.array([t[0] for t in self._human_terms])
        self._minus = np.array([t[1] for t in self._human_terms])
        self._is_pair = np.array([self.terms.b[k] >= 0 for k in range(self.terms.n)])
        self._thumb_pair = np.array(
            [k for k, (f1, _f2) in zip(np.flatnonzero(self._is_pair), self._pairs, strict=True) if f1 == "thumb"],
            dtype=int,
        )
        self._thumb_pair_finger = [f2 for f1, f2 in self._pairs if f1 == "thumb"]
        self.pinching = np.zeros(len(self._thumb_pair), dtype=bool)
        sc = config.solver_config
        if config.self_collision and sc.collision_weight == 0:
            from dataclasses import replace

            sc = replace(sc, collision_weight=1.0)
        self.solver = make_solver(config.solver, robot, self.terms, sc)

    # ------------------------------------------------------------------------------------------ targets
    def targets(self, kp: HandKeypoints) -> np.ndarray:
        """The robot target vectors (T, 3) [m] (palm frame) of canonical keypoints, before pinch projection."""
        h = kp.positions
        minus = np.where((self._minus >= 0)[:, None], h[np.maximum(self._minus, 0)], 0.0)
        return self.scaling * (h[self._plus] - minus) @ self.R.T

    def human_keypoints_for(self, q: np.ndarray) -> np.ndarray:
        """Human keypoints (21, 3) whose vector/position targets the robot reaches exactly at ``q``.

        The inverse of the keypoint mapping, for round-trip tests: the ``human_hand`` model's neutral keypoints,
        with every keypoint that has a robot frame replaced by the robot frame mapped back to the human side.
        ``vector`` keeps the human model's finger bases (its terms are relative to them); ``dexpilot`` also maps
        the finger bases back from the robot's (``position``'s offset), so that its fingertip-to-fingertip
        vectors agree with the per-finger ones. A DexPilot pair whose tips come within ``pinch_on_m`` is still
        projected to a pinch, by design, and is then not reached exactly.
        """
        human = _human_model_keypoints().copy()
        if self.side == "left":  # the model is a right hand: its mirror image is a left hand's geometry
            human[:, 1] *= -1.0
        P = self.solver.points(self.robot.check_q(q))
        frames = self.terms.frames
        back = self.R.T / self.scaling
        for frame, idx, _f, hbase, p_base in self.entries:
            p = P[frames.index(frame)]
            if self.config.method == "vector":
                human[idx] = human[hbase] + back @ (p - p_base)
            else:
                human[idx] = back @ (p - self.offset)
                if self.config.method == "dexpilot":
                    human[hbase] = back @ (p_base - self.offset)
        return human

    def fingertip_positions(self, q: np.ndarray) -> np.ndarray:
        """The robot's fingertip positions (n_fingers, 3) [m] in its root frame."""
        return self.robot.frame_positions(q, list(self.robot.config.fingertips.values()))

    # ------------------------------------------------------------------------------------------ solve
    def _retarget(self, kp: HandKeypoints) -> RetargetResult:
        targets = self.targets(kp)
        weights = self.terms.weights
        info: dict[str, Any] = {"method": self.method, "solver": self.config.solver}
        if self.method == "dexpilot":
            targets, weights = self._pinch_projection(kp, targets)
            info["pinch"] = {f: bool(p) for f, p in zip(self._thumb_pair_finger, self.pinching, strict=True)}
        q_prev = self.q
        q, stats = self.solver.solve(targets, q_prev, q_prev, weights)
        self.q = q
        error = np.linalg.norm(self.solver.vectors(q) - targets, axis=1)
        info.update(iterations=stats.iterations, converged=stats.converged, cost=stats.cost)
        if kp.info.get("degenerate_frame"):
            info["degenerate_frame"] = True
        delta, winfo = self.wrist.step(kp.T_ref_wrist)
        info.update(winfo)
        return self._result(q, error, self.target_names, delta, info)

    def _pinch_projection(self, kp: HandKeypoints, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        h = kp.positions
        weights = self.terms.weights.copy()
        targets = targets.copy()
        for j, k in enumerate(self._thumb_pair):
            d = float(np.linalg.norm(h[self._plus[k]] - h[self._minus[k]]))
            if self.pinching[j]:
                self.pinching[j] = d < cfg.pinch_off_m
            else:
                self.pinching[j] = d < cfg.pinch_on_m
            if self.pinching[j]:
                v = targets[k]
                n = float(np.linalg.norm(v))
                targets[k] = v / n * cfg.pinch_distance_m if n > 1e-9 else np.zeros(3)
                weights[k] = cfg.pinch_weight
        return targets, weights

    def reset(self, q: np.ndarray | None = None) -> None:
        """Forget the previous frame (warm start, smoothness, pinch state, wrist pose, solver damping)."""
        super().reset(q)
        self.pinching[:] = False
        self.solver.reset()
