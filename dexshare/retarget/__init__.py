"""Retargeting: human hand keypoints -> robot joints and actions.

``load_retargeter(robot, method=...)`` builds one: ``vector``, ``position``, ``dexpilot`` for dexterous hands
(``allegro_right``, ``allegro_left``, ``human_hand``), ``gripper`` for parallel grippers (``panda_gripper``),
``arm`` for an arm with a gripper (``panda_arm``: wrist delta -> end-effector target -> arm IK).
"""

from __future__ import annotations

from typing import Any

from dexshare.retarget.base import METHODS, RetargetConfig, Retargeter, RetargetResult
from dexshare.retarget.objectives import hand_methods
from dexshare.retarget.pipeline import PipelineConfig, PipelineStep, RetargetPipeline
from dexshare.retarget.solver import SOLVERS, SolverConfig

__all__ = [
    "METHODS",
    "SOLVERS",
    "PipelineConfig",
    "PipelineStep",
    "RetargetConfig",
    "RetargetPipeline",
    "RetargetResult",
    "Retargeter",
    "SolverConfig",
    "default_method",
    "load_retargeter",
]

_DEFAULT_METHOD = {"hand": "vector", "gripper": "gripper", "arm": "arm"}
_KIND_METHODS = {"gripper": ("gripper",), "arm": ("arm",)}  # a hand: the registered hand methods


def default_method(kind: str) -> str:
    """The default method for a robot kind (hand: vector, gripper: gripper, arm: arm)."""
    return _DEFAULT_METHOD[kind]


def load_retargeter(robot: Any, method: str | None = None, **options: Any) -> Retargeter:
    """A retargeter for ``robot`` (a name, a ``robot.yaml`` path or a ``RobotModel``).

    Args:
        robot: which robot.
        method: ``vector``, ``position``, ``dexpilot`` (hands; or a method registered in
            :data:`~dexshare.retarget.objectives.HAND_OBJECTIVES`), ``gripper``, ``arm``; default by robot kind.
        options: fields of :class:`RetargetConfig` (``solver="placo"``, ``mirror=True``, ``scaling=...``,
            ``self_collision=True``, ``solver_config=SolverConfig(...)``...).

    Raises:
        UnknownRobotError, UnknownChoiceError (method or solver not valid for this robot), UnknownFieldError.

    """
    from dataclasses import fields

    from dexshare.errors import UnknownChoiceError, UnknownFieldError
    from dexshare.robot import load_robot
    from dexshare.robot.model import RobotModel

    model = robot if isinstance(robot, RobotModel) else load_robot(robot)
    valid = hand_methods() if model.kind == "hand" else _KIND_METHODS[model.kind]
    method = method or _DEFAULT_METHOD[model.kind]
    if method not in valid:
        raise UnknownChoiceError(f"method for the {model.kind} robot {model.name!r}", method, valid)
    names = [f.name for f in fields(RetargetConfig)]
    for key in options:
        if key not in names:
            raise UnknownFieldError(key, [n for n in names if n != "method"])
    config = RetargetConfig(method=method, **options)
    if model.kind == "hand":
        from dexshare.retarget.hand import HandRetargeter

        return HandRetargeter(model, config)
    if model.kind == "arm":
        from dexshare.retarget.arm import ArmRetargeter

        return ArmRetargeter(model, config)
    from dexshare.retarget.gripper import GripperRetargeter

    return GripperRetargeter(model, config)
