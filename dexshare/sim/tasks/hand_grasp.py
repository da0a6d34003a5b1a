"""The Allegro power-grasp primitive shared by the hand tasks (joint order of ``allegro_right``)."""

from __future__ import annotations

import numpy as np

#: Open hand: fingers straight, thumb rotated under the palm and extended.
HAND_OPEN = np.array([0.0, 0.0, 0.0, 0.0] * 3 + [1.35, 0.3, 0.0, 0.0])
#: Power grasp targets: fingers curled (MCP, PIP, DIP), thumb opposed and curled; the object stops them.
HAND_CLOSED = np.array([0.0, 1.2, 1.0, 0.8] * 3 + [1.35, 0.6, 1.0, 1.0])
#: Height of the palm's wrist frame (``palm_link``) above the top of a grasped object [m].
PALM_DEPTH = 0.014
#: Distance along the fingers from ``palm_link`` to the centre of the grasp [m].
PALM_REACH = 0.045
