"""Hand-retargeting methods: one :class:`HandObjective` subclass per method, in a registry.

Built-in: ``vector`` (:mod:`.vector`), ``position`` (:mod:`.position`), ``dexpilot`` (:mod:`.dexpilot`). A new
method is a new module with one subclass, registered under its name::

    from dexshare.retarget.objectives import HAND_OBJECTIVES, HandObjective

    class MyObjective(HandObjective): ...

    HAND_OBJECTIVES.register("mine", MyObjective)
    load_retargeter("allegro_right", "mine")   # RetargetConfig and load_retargeter read the registry

A built-in method is also added to ``_builtin_objectives`` below. Looking up a name that is not registered raises
:class:`~dexshare.errors.UnknownRetargetMethodError`, which lists the registered names.
"""

from __future__ import annotations

from dexshare.errors import UnknownRetargetMethodError
from dexshare.registry import Registry
from dexshare.retarget.objectives.base import (
    HandCorrespondence,
    HandObjective,
    KeypointFrame,
    ObjectiveTerm,
    keypoint_weight,
)

__all__ = [
    "HAND_OBJECTIVES",
    "HandCorrespondence",
    "HandObjective",
    "KeypointFrame",
    "ObjectiveTerm",
    "hand_methods",
    "keypoint_weight",
]


def _builtin_objectives(registry: Registry[type[HandObjective]]) -> None:
    from dexshare.retarget.objectives.dexpilot import DexPilotObjective
    from dexshare.retarget.objectives.position import PositionObjective
    from dexshare.retarget.objectives.vector import VectorObjective

    registry.register("vector", VectorObjective)
    registry.register("position", PositionObjective)
    registry.register("dexpilot", DexPilotObjective)


#: Method name -> :class:`HandObjective` subclass.
HAND_OBJECTIVES: Registry[type[HandObjective]] = Registry(
    "hand retargeting method", UnknownRetargetMethodError, _builtin_objectives
)


def hand_methods() -> tuple[str, ...]:
    """The registered hand-retargeting method names, sorted."""
    return tuple(HAND_OBJECTIVES.names())
