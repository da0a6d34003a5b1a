"""The one operator registry: every operator the SDK, the loop and the CLIs build by name.

``make_operator(name, **kwargs)`` builds any registered operator from its constructor's keyword arguments.
The *task operators* (:data:`TASK_OPERATORS`) need nothing but a task, a skill level and a seed, so the loop
and the CLIs build them with ``build_operator(name, task, skill=..., seed=...)``:

- ``expert``: the task's scripted expert (:class:`~dexshare.operators.expert.ExpertOperator`);
- ``noisy_expert``: that expert behind a :class:`~dexshare.operators.base.NoisyPilot` and a
  :class:`~dexshare.operators.base.LaggyPilot` (ε and p per skill in :data:`NOISY_EXPERT_SKILLS`);
- ``simulated_human``: :class:`~dexshare.operators.human.SimulatedHuman`.

The others wrap or replay what they are given: ``action_replay``, ``noisy_pilot``, ``laggy_pilot``, ``proxy``
(:class:`~dexshare.operators.proxy.BCProxyOperator`) and ``replay``
(:class:`~dexshare.operators.proxy.ReplayOperator`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from dexshare.errors import InvalidFieldError, UnknownChoiceError, UnknownOperatorError
from dexshare.operators.base import ActionReplayOperator, LaggyPilot, NoisyPilot, Operator
from dexshare.registry import Registry

if TYPE_CHECKING:
    from dexshare.operators.skill import SkillLevel
    from dexshare.sim import Task

__all__ = [
    "NOISY_EXPERT_SKILLS",
    "TASK_OPERATORS",
    "build_operator",
    "list_operators",
    "make_operator",
    "register_operator",
]

NOISY_EXPERT_SKILLS: dict[str, tuple[float, float]] = {"expert": (0.1, 0.1), "novice": (0.3, 0.3)}
"""skill -> (ε of :class:`NoisyPilot`, p of :class:`LaggyPilot`) of the ``noisy_expert`` operator."""

TASK_OPERATORS = ("expert", "noisy_expert", "simulated_human")
"""Operators built from a task alone: ``build_operator(name, task, skill=..., seed=...)``."""


def _lazy(path: str) -> Callable[..., Operator]:
    """A factory that imports ``module:Class`` when first called (those modules import heavy layers)."""

    def factory(**kwargs: Any) -> Operator:
        module, attr = path.split(":")
        cls: Callable[..., Operator] = getattr(importlib.import_module(module), attr)
        return cls(**kwargs)

    return factory


def _expert(*, task: Task, skill: str | None = None, seed: int = 0) -> Operator:
    from dexshare.operators.expert import ExpertOperator

    return ExpertOperator(task)


def _noisy_expert(*, task: Task, skill: str = "novice", seed: int = 0) -> Operator:
    from dexshare.operators.expert import ExpertOperator
    from dexshare.sim.bounds import action_bounds

    if skill not in NOISY_EXPERT_SKILLS:
        raise UnknownChoiceError("noisy_expert skill", skill, NOISY_EXPERT_SKILLS)
    eps, p = NOISY_EXPERT_SKILLS[skill]
    low, high = action_bounds(task)
    return LaggyPilot(NoisyPilot(ExpertOperator(task), eps, low, high, seed=seed), p, seed=seed + 1)


def _builtins(registry: Registry[Callable[..., Operator]]) -> None:
    registry.register("action_replay", ActionReplayOperator)
    registry.register("noisy_pilot", NoisyPilot)
    registry.register("laggy_pilot", LaggyPilot)
    registry.register("expert", _expert)
    registry.register("noisy_expert", _noisy_expert)
    registry.register("simulated_human", _lazy("dexshare.operators.human:SimulatedHuman"))
    registry.register("proxy", _lazy("dexshare.operators.proxy:BCProxyOperator"))
    registry.register("replay", _lazy("dexshare.operators.proxy:ReplayOperator"))


_REGISTRY: Registry[Callable[..., Operator]] = Registry("operator", UnknownOperatorError, builtins=_builtins)


def register_operator(name: str, factory: Callable[..., Operator]) -> Callable[..., Operator]:
    """Register an operator class (or factory taking keyword arguments) under ``name`` (duplicates rejected)."""
    return _REGISTRY.register(name, factory)


def list_operators() -> list[str]:
    """Names of the registered operators."""
    return _REGISTRY.names()


def make_operator(name: str, **kwargs: Any) -> Operator:
    """Build the operator registered under ``name`` with ``kwargs``."""
    op = _REGISTRY.get(name)(**kwargs)
    if not isinstance(op, Operator):
        raise InvalidFieldError("operator factory", name, "a factory returning an Operator")
    return op


def build_operator(name: str, task: Task, *, skill: str | SkillLevel | None = None, seed: int = 0) -> Operator:
    """The task operator ``name`` (one of :data:`TASK_OPERATORS`) for ``task`` at a skill level.

    ``skill``: a level's name or a :class:`~dexshare.operators.skill.SkillLevel` (None: the operator's default).
    """
    if name not in TASK_OPERATORS:
        raise UnknownChoiceError("operator", name, TASK_OPERATORS)
    kwargs: dict[str, Any] = {"task": task, "seed": seed}
    if skill is not None:
        kwargs["skill"] = skill
    return make_operator(name, **kwargs)
