"""A process-local link from a simulated robot to a teleoperator in the same process (LeRobot's plugins use it).

LeRobot's recorder asks the robot for an observation, then the teleoperator for an action, and gives the
teleoperator nothing of the robot. A dexshare agent sharing control needs the robot's state, and the
teleoperator must know, before any motion, which task and which action names the robot has. The dexshare
simulated robot therefore publishes a :class:`SimLink` under a name (``"dexshare"`` by default) when it connects,
updates its state at every observation and withdraws it when it disconnects; the teleoperator looks it up.
Nothing crosses a process boundary.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np


@dataclass
class SimLink:
    """What a connected simulated robot tells a teleoperator.

    Attributes:
        task: the task's registry name.
        robot: the task's robot registry name.
        action_names: the robot's action feature names, in order.
        state_size: length of the task's observation vector.
        control_hz: the task's control rate [Hz].
        initial_tail: the joint part of the robot's command at the start of the current episode.
        state: the task's latest observation (``None`` before the first one).
        episode: the current episode's index since the robot connected.

    """

    task: str
    robot: str
    action_names: tuple[str, ...]
    state_size: int
    control_hz: float
    initial_tail: np.ndarray
    state: np.ndarray | None = None
    episode: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def publish_state(self, state: np.ndarray, episode: int) -> None:
        """The robot's newest observation (thread-safe)."""
        with self._lock:
            self.state, self.episode = np.asarray(state, dtype=float).copy(), int(episode)

    def latest_state(self) -> np.ndarray | None:
        """A copy of the newest observation, or ``None``."""
        with self._lock:
            return None if self.state is None else self.state.copy()


_LINKS: dict[str, SimLink] = {}
_LOCK = threading.Lock()


def publish(name: str, link: SimLink) -> None:
    """Make ``link`` the one of ``name`` (a robot that reconnects replaces its own)."""
    with _LOCK:
        _LINKS[name] = link


def lookup(name: str) -> SimLink | None:
    """The link published under ``name``, or ``None`` (no dexshare simulated robot is connected)."""
    with _LOCK:
        return _LINKS.get(name)


def withdraw(name: str, link: SimLink | None = None) -> None:
    """Remove the link of ``name`` (only if it is ``link``, when given)."""
    with _LOCK:
        if link is None or _LINKS.get(name) is link:
            _LINKS.pop(name, None)
