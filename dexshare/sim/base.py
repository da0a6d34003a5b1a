"""The plug points of the simulation layer: :class:`Task` (gymnasium-style), :class:`Expert`, their configs.

A task is built by :func:`dexshare.sim.make`; ``reset(seed) -> (obs, info)`` and
``step(action) -> (obs, reward, terminated, truncated, info)``. ``obs`` is a flat float32 vector laid out as
:attr:`TaskSpec.obs_layout`; ``info`` carries ``success`` (judged from physical state only), ``clipped``
(which action parts were clipped to their bounds), and the privileged simulator state (``info["state"]``,
for diagnostics: the built-in experts decide from ``obs`` alone).
"""

from __future__ import annotations

import abc
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError


@dataclass(frozen=True)
class TaskConfig:
    """Options common to every task (``dexshare.sim.make(name, **options)``).

    Attributes:
        horizon: control steps per episode; 0 means the task's default horizon.
        control_hz: control rate [Hz]: one action per ``1 / control_hz`` s.
        physics_dt: physics time step [s]; ``1 / control_hz`` must be a whole number of steps.
        max_dp: bound on each component of ``dp`` [m per control step].
        max_dr: bound on the norm of ``dr`` [rad per control step].
        strict_actions: if true an out-of-bounds action raises ``InvalidActionError``; if false (default) it is
            clipped to the bounds and ``info["clipped"]`` names the parts that were clipped.

    """

    horizon: int = 0
    control_hz: float = 20.0
    physics_dt: float = 0.002
    max_dp: float = 0.03
    max_dr: float = 0.2
    strict_actions: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or self.horizon < 0:
            raise InvalidFieldError("horizon", self.horizon, "an integer >= 0 (0: the task's default)")
        if not (isinstance(self.control_hz, (int, float)) and 0.0 < self.control_hz <= 1000.0):
            raise InvalidFieldError("control_hz", self.control_hz, "a rate in (0, 1000] Hz")
        if not (isinstance(self.physics_dt, (int, float)) and 1e-4 <= self.physics_dt <= 0.01):
            raise InvalidFieldError("physics_dt", self.physics_dt, "a time step in [0.0001, 0.01] s")
        ratio = 1.0 / (self.control_hz * self.physics_dt)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise InvalidFieldError(
                "physics_dt", self.physics_dt, f"a step that divides the control period 1/{self.control_hz} s evenly"
            )
        if not (isinstance(self.max_dp, (int, float)) and 0.0 < self.max_dp <= 0.2):
            raise InvalidFieldError("max_dp", self.max_dp, "a bound in (0, 0.2] m per control step")
        if not (isinstance(self.max_dr, (int, float)) and 0.0 < self.max_dr <= math.pi / 2):
            raise InvalidFieldError("max_dr", self.max_dr, "a bound in (0, pi/2] rad per control step")
        if not isinstance(self.strict_actions, bool):
            raise InvalidFieldError("strict_actions", self.strict_actions, "true or false")

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(1.0 / (self.control_hz * self.physics_dt))


@dataclass(frozen=True)
class TaskSpec:
    """What a task is: its robot, sizes, rates and the layout of its vectors (``dexshare tasks --json``).

    Attributes:
        name: registry name.
        robot: the robot registry name (``allegro_right``, ``panda_gripper``).
        description: one line.
        obs_layout: ``(name, size)`` segments of ``obs`` in order.
        action_layout: ``(name, size)`` segments of the action in order.
        horizon: control steps per episode.
        control_hz, physics_hz: control and physics rates [Hz].
        max_dp, max_dr: the action bounds of the wrist delta [m], [rad] per control step.

    """

    name: str
    robot: str
    description: str
    obs_layout: tuple[tuple[str, int], ...]
    action_layout: tuple[tuple[str, int], ...]
    horizon: int
    control_hz: float
    physics_hz: float
    max_dp: float
    max_dr: float

    @property
    def obs_size(self) -> int:
        """Length of ``obs``."""
        return sum(n for _, n in self.obs_layout)

    @property
    def action_size(self) -> int:
        """Length of an action."""
        return sum(n for _, n in self.action_layout)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "name": self.name,
            "robot": self.robot,
            "description": self.description,
            "obs_size": self.obs_size,
            "action_size": self.action_size,
            "horizon": self.horizon,
            "control_hz": self.control_hz,
            "physics_hz": self.physics_hz,
            "max_dp": self.max_dp,
            "max_dr": self.max_dr,
            "obs_layout": [[n, s] for n, s in self.obs_layout],
            "action_layout": [[n, s] for n, s in self.action_layout],
        }


class Expert(abc.ABC):
    """A scripted expert: an observation -> an action in the task's action space.

    ``expert = task.make_expert(); a = expert.act(obs, info)``; :attr:`phase` names what it is doing. The
    built-in experts (:class:`~dexshare.sim.experts.ReactiveExpert`) are policies of ``obs`` alone and keep no
    state; call :meth:`reset` at the start of every episode for experts that do.
    """

    phase: str = "idle"

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the previous episode."""

    @abc.abstractmethod
    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The next action (float64, the task's action size) from the last ``obs`` and ``info``."""


class Task(abc.ABC):
    """A simulated manipulation task with a gymnasium-style API.

    Subclasses set :attr:`spec` and implement the abstract methods; see :class:`dexshare.sim.mujoco_task.MujocoTask`
    for the MuJoCo implementation every built-in task shares.
    """

    spec: TaskSpec
    config: TaskConfig

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Wrap each subclass's ``reset``: a seed other than ``None`` or an integer >= 0 raises ``InvalidSeedError``."""
        super().__init_subclass__(**kwargs)
        reset = cls.__dict__.get("reset")
        if reset is None or getattr(reset, "__isabstractmethod__", False):
            return

        @functools.wraps(reset)
        def checked_reset(self: Task, seed: int | None = None, *args: Any, **kw: Any) -> Any:
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
                from dexshare.errors import InvalidSeedError

                name = getattr(getattr(self, "spec", None), "name", "?")
                raise InvalidSeedError(f"task {name!r}: reset seed {seed!r} is invalid; valid: None or an integer >= 0")
            return reset(self, seed, *args, **kw)

        cls.reset = checked_reset  # type: ignore[method-assign]

    @property
    def name(self) -> str:
        """Registry name."""
        return self.spec.name

    @property
    def obs_size(self) -> int:
        """Length of ``obs``."""
        return self.spec.obs_size

    @property
    def action_size(self) -> int:
        """Length of an action."""
        return self.spec.action_size

    @property
    def horizon(self) -> int:
        """Control steps per episode."""
        return self.spec.horizon

    @abc.abstractmethod
    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode from a randomised initial state drawn from ``seed``; returns ``(obs, info)``."""

    @abc.abstractmethod
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action for one control period; returns ``(obs, reward, terminated, truncated, info)``."""

    @abc.abstractmethod
    def make_expert(self) -> Expert:
        """A scripted expert for this task."""

    @abc.abstractmethod
    def render(self, width: int = 640, height: int = 480, camera: str | None = None) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 of the current state."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release renderers and other resources."""
