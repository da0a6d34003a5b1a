"""The ``dexpilot`` method (Handa et al., 2020): the vector terms plus fingertip-to-fingertip vectors, with pinches.

A thumb-finger pair whose human tips come closer than ``pinch_on_m`` is *projected* to a pinch: its target
becomes ``pinch_distance_m`` long (same direction) and its weight ``pinch_weight``, until the human tips separate
beyond ``pinch_off_m`` (hysteresis; ``RetargetConfig``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import RetargetError
from dexshare.retarget.objectives.base import HandCorrespondence, KeypointFrame, ObjectiveTerm
from dexshare.retarget.objectives.vector import VectorObjective

if TYPE_CHECKING:
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget.base import RetargetConfig

_OTHERS = ("index", "middle", "ring", "pinky")


class DexPilotObjective(VectorObjective):
    """The :class:`VectorObjective` terms, then one term per fingertip pair (see the module docstring).

    The pairs are the thumb with each other finger, then the other fingers with each other; a pair term
    ``<tip2>-<tip1>`` is the vector from the first finger's tip frame to the second's (weight 1).

    Attributes:
        pairs: the fingertip pairs ``(finger1, finger2)``, in term order.
        pinching: (n,) bool, one per thumb pair (``pinch_fingers`` order): whether the pair is pinching now.
        pinch_fingers: the other finger of each thumb pair.

    """

    def __init__(self, correspondence: HandCorrespondence, config: RetargetConfig) -> None:
        tips = correspondence.tips
        if "thumb" not in tips or len(tips) < 2:
            raise RetargetError(f"robot {correspondence.robot!r}: dexpilot needs a thumb tip and another fingertip")
        others = [f for f in _OTHERS if f in tips]
        self._tips: dict[str, KeypointFrame] = tips
        self.pairs = [("thumb", f) for f in others] + [
            (f1, f2) for i, f1 in enumerate(others) for f2 in others[i + 1 :]
        ]
        super().__init__(correspondence, config)
        first = len(self.terms) - len(self.pairs)
        thumb = [(first + j, f2) for j, (f1, f2) in enumerate(self.pairs) if f1 == "thumb"]
        #: (term index, human plus index, human minus index) of each thumb pair.
        self._thumb_terms = [(k, self.terms[k].plus, self.terms[k].minus) for k, _ in thumb]
        self.pinch_fingers = [f for _, f in thumb]
        self.pinching = np.zeros(len(thumb), dtype=bool)

    def build_terms(self) -> list[ObjectiveTerm]:
        """The vector terms, then the fingertip pairs."""
        c, tips = self.correspondence, self._tips
        terms = super().build_terms()
        for f1, f2 in self.pairs:
            t1, t2 = tips[f1], tips[f2]
            a, b = c.frame_index(t2.frame), c.frame_index(t1.frame)
            terms.append(ObjectiveTerm(f"{t2.frame}-{t1.frame}", a, b, np.zeros(3), 1.0, t2.keypoint, t1.keypoint))
        return terms

    def adjust(
        self, kp: HandKeypoints, targets: np.ndarray, weights: np.ndarray, info: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Project the thumb pairs that pinch (hysteresis on the human tip distance).

        Adds ``info["pinch"]``: the other finger of each thumb pair -> whether the pair pinches.
        """
        cfg = self.config
        h = kp.positions
        weights = weights.copy()
        targets = targets.copy()
        for j, (k, plus, minus) in enumerate(self._thumb_terms):
            d = float(np.linalg.norm(h[plus] - h[minus]))
            if self.pinching[j]:
                self.pinching[j] = d < cfg.pinch_off_m
            else:
                self.pinching[j] = d < cfg.pinch_on_m
            if self.pinching[j]:
                v = targets[k]
                n = float(np.linalg.norm(v))
                targets[k] = v / n * cfg.pinch_distance_m if n > 1e-9 else np.zeros(3)
                weights[k] = cfg.pinch_weight
        info["pinch"] = {f: bool(p) for f, p in zip(self.pinch_fingers, self.pinching, strict=True)}
        return targets, weights

    def human_keypoints(self, P: np.ndarray) -> np.ndarray:
        """Tips and bases both mapped back through the offset, so the pair vectors agree with the per-finger ones.

        A pair whose tips come within ``pinch_on_m`` is still projected to a pinch, by design, and is then not
        reached exactly.
        """
        c = self.correspondence
        human = c.human_neutral.copy()
        back = c.R_palm_human.T / c.scaling
        for e in c.entries:
            human[e.keypoint] = back @ (P[c.frame_index(e.frame)] - c.offset)
            human[e.base_keypoint] = back @ (e.p_base - c.offset)
        return human

    def reset(self) -> None:
        """No pair is pinching."""
        self.pinching[:] = False
