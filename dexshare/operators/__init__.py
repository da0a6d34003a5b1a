"""Operators: whoever produces the human action a_h, behind the one :class:`Operator` ABC, with one registry.

- :mod:`dexshare.operators.base`: :class:`Operator`, :class:`OperatorAction`, the wrappers
  (:class:`NoisyPilot`, :class:`LaggyPilot`) and :class:`ActionReplayOperator`;
- :mod:`dexshare.operators.expert`: the task's scripted expert as an operator;
- :mod:`dexshare.operators.skill`: :class:`SkillLevel`, the human failure modes, one parameter each;
- :mod:`dexshare.operators.calibration`: the ``typical`` severity fitted to the unassisted human baseline;
- :mod:`dexshare.operators.human`: :class:`SimulatedHuman` (a simulated hand seen through measured camera
  noise, retargeted like a real one);
- :mod:`dexshare.operators.proxy`: a behaviour-cloned proxy of a recorded human, and dataset replay;
- :mod:`dexshare.operators.registry`: ``make_operator`` / ``build_operator`` / ``register_operator``.

Names are resolved on first use so that importing this package stays light.
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "ActionReplayOperator": "dexshare.operators.base",
    "LaggyPilot": "dexshare.operators.base",
    "NoisyPilot": "dexshare.operators.base",
    "Operator": "dexshare.operators.base",
    "OperatorAction": "dexshare.operators.base",
    "OperatorWrapper": "dexshare.operators.base",
    "ExpertOperator": "dexshare.operators.expert",
    "SimulatedHuman": "dexshare.operators.human",
    "SkillLevel": "dexshare.operators.skill",
    "BCProxyOperator": "dexshare.operators.proxy",
    "ReplayOperator": "dexshare.operators.proxy",
    "NOISY_EXPERT_SKILLS": "dexshare.operators.registry",
    "TASK_OPERATORS": "dexshare.operators.registry",
    "build_operator": "dexshare.operators.registry",
    "list_operators": "dexshare.operators.registry",
    "make_operator": "dexshare.operators.registry",
    "register_operator": "dexshare.operators.registry",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
