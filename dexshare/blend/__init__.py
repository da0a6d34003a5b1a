"""Shared control: blenders mix the human action with an agent's, control-ratio policies choose γ.

γ is the agent's share everywhere: γ = 0 the human alone, γ = 1 full autonomy.
"""

from __future__ import annotations

from dexshare.blend.base import Blender, BlendResult, check_gamma
from dexshare.blend.blenders import (
    BLENDERS,
    ConfidenceBlender,
    DiffusionBlender,
    IdentityBlender,
    LinearBlender,
    make_blender,
)
from dexshare.blend.influence import human_influence
from dexshare.blend.ratio import AdaptiveRatio, ControlRatio, FixedRatio, ManualRatio, RatioUpdate
from dexshare.blend.schedule import OutcomeSchedule

__all__ = [
    "BLENDERS",
    "AdaptiveRatio",
    "BlendResult",
    "Blender",
    "ConfidenceBlender",
    "ControlRatio",
    "DiffusionBlender",
    "FixedRatio",
    "IdentityBlender",
    "LinearBlender",
    "ManualRatio",
    "OutcomeSchedule",
    "RatioUpdate",
    "check_gamma",
    "human_influence",
    "make_blender",
]
