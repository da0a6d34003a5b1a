"""The ``vector`` method: each robot keypoint frame's vector from its finger's base matches the human one."""

from __future__ import annotations

import numpy as np

from dexshare.retarget.objectives.base import HandObjective, ObjectiveTerm, keypoint_weight


class VectorObjective(HandObjective):
    """Each robot keypoint frame's vector from its finger's base matches the human vector from the finger's base.

    The human vector (from the finger's base keypoint) is scaled and rotated into the palm frame. Independent of
    the palm's proportions; one chain per finger. Terms are named ``<frame>-base``.
    """

    def build_terms(self) -> list[ObjectiveTerm]:
        """One term per robot keypoint frame, relative to the finger's base (weight 1 at tips, 0.5 elsewhere)."""
        c = self.correspondence
        return [
            ObjectiveTerm(
                f"{e.frame}-base",
                c.frame_index(e.frame),
                -1,
                e.p_base,
                keypoint_weight(e.keypoint),
                e.keypoint,
                e.base_keypoint,
            )
            for e in c.entries
        ]

    def human_keypoints(self, P: np.ndarray) -> np.ndarray:
        """The ``human_hand`` neutral keypoints with each mapped keypoint moved to ``base + (p - p_base) / s``."""
        c = self.correspondence
        human = c.human_neutral.copy()
        back = c.R_palm_human.T / c.scaling
        for e in c.entries:
            human[e.keypoint] = human[e.base_keypoint] + back @ (P[c.frame_index(e.frame)] - e.p_base)
        return human
