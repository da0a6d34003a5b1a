"""MuJoCo manipulation tasks: the test bed of shared control and joint learning.

``task = dexshare.sim.make("gripper_pick_place", horizon=300)`` builds a registered task; its options are the
fields of :class:`TaskConfig`. ``list_tasks()`` names them; :func:`register_task` adds one (a callable taking
a :class:`TaskConfig` and returning a :class:`Task`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from dexshare.config import from_mapping
from dexshare.errors import UnknownTaskError
from dexshare.registry import Registry
from dexshare.sim.base import Expert, Task, TaskConfig, TaskSpec

__all__ = ["Expert", "Task", "TaskConfig", "TaskSpec", "list_tasks", "make", "register_task"]

TaskFactory = Callable[[TaskConfig], Task]


def _builtin_tasks(registry: Registry[TaskFactory]) -> None:
    from dexshare.sim.tasks import BUILTIN_TASKS

    for cls in BUILTIN_TASKS:
        registry.register(cls.task_name, cls)


_REGISTRY: Registry[TaskFactory] = Registry("task", UnknownTaskError, _builtin_tasks)


def register_task(name: str, factory: TaskFactory) -> TaskFactory:
    """Register ``factory`` (TaskConfig -> Task) under ``name``; raises DuplicateNameError if taken."""
    return _REGISTRY.register(name, factory)


def list_tasks() -> list[str]:
    """Names of the registered tasks."""
    return _REGISTRY.names()


def make(name: str, **config: Any) -> Task:
    """Build the task ``name``; keyword options are :class:`TaskConfig` fields.

    Raises:
        UnknownTaskError: no task of that name (the message lists the registered tasks).
        UnknownFieldError / InvalidFieldError: an option is not a TaskConfig field or has an invalid value.

    """
    factory = _REGISTRY.get(name)
    return factory(from_mapping(TaskConfig, config, source=f"task {name!r} options"))
