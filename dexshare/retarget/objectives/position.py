"""The ``position`` method: each robot keypoint frame matches the human keypoint's position in the palm."""

from __future__ import annotations

import numpy as np

from dexshare.retarget.objectives.base import HandObjective, ObjectiveTerm, keypoint_weight


class PositionObjective(HandObjective):
    """Each robot keypoint frame matches its human keypoint's position, mapped into the palm frame.

    The mapping scales, rotates and shifts by :attr:`HandCorrespondence.offset` (the mean mismatch of the finger
    bases of the ``human_hand`` model and the robot).

    Terms are named after their frame.
    """

    def build_terms(self) -> list[ObjectiveTerm]:
        """One term per robot keypoint frame, from the constant offset (weight 1 at tips, 0.5 elsewhere)."""
        c = self.correspondence
        return [
            ObjectiveTerm(e.frame, c.frame_index(e.frame), -1, c.offset, keypoint_weight(e.keypoint), e.keypoint, -1)
            for e in c.entries
        ]

    def human_keypoints(self, P: np.ndarray) -> np.ndarray:
        """The ``human_hand`` neutral keypoints with each mapped keypoint moved to ``(p - offset) / s``."""
        c = self.correspondence
        human = c.human_neutral.copy()
        back = c.R_palm_human.T / c.scaling
        for e in c.entries:
            human[e.keypoint] = back @ (P[c.frame_index(e.frame)] - c.offset)
        return human
