"""Operators: whoever produces the human action a_h that reaches the SDK, behind one :class:`Operator` ABC.

An operator is reset with a seed at the start of an episode and asked for one action per control step:
``act(obs, info) -> OperatorAction(action (D,), hand_keypoints (21, 3) | None, info)``. The base class
validates every action (shape (D,), finite; keypoints (21, 3) [m], finite) so that a broken operator fails
loudly at the step that broke it. Variants implement ``_reset`` and ``_act`` only.

Wrappers around any base operator, from the shared-autonomy literature (the "noisy" and "laggy" pilots of
Reddy et al., 2018), model an imperfect human:

- :class:`NoisyPilot`: with probability ε the action is replaced by one drawn uniformly from [low, high];
- :class:`LaggyPilot`: with probability p the previous step's output (action and keypoints) is repeated.

Both always step their base operator, so the base's own trajectory and random stream do not depend on the
wrapper, and both say in ``info`` what they did at each step (never silently).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError, OperatorActionError

__all__ = [
    "ActionReplayOperator",
    "LaggyPilot",
    "NoisyPilot",
    "Operator",
    "OperatorAction",
    "OperatorWrapper",
]


@dataclass(frozen=True)
class OperatorAction:
    """One step of an operator.

    Attributes:
        action: (D,) the human action a_h in the robot's action space (README "Conventions").
        hand_keypoints: (21, 3) [m] the operator's hand keypoints behind the action, or None (no hand).
        info: what the operator did at this step (read-only).

    """

    action: np.ndarray
    hand_keypoints: np.ndarray | None = None
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        action = np.array(self.action, dtype=np.float64)
        action.setflags(write=False)
        object.__setattr__(self, "action", action)
        if self.hand_keypoints is not None:
            kp = np.array(self.hand_keypoints, dtype=np.float64)
            kp.setflags(write=False)
            object.__setattr__(self, "hand_keypoints", kp)
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))


class Operator(ABC):
    """The source of the human action a_h (a simulated human, a BC proxy, a replay, a real teleoperator).

    Args:
        action_dim: D, the length of every action.

    """

    name = "operator"

    def __init__(self, action_dim: int) -> None:
        if isinstance(action_dim, bool) or not isinstance(action_dim, int) or action_dim < 1:
            raise InvalidFieldError("action_dim", action_dim, "a positive integer")
        self.action_dim = action_dim
        self._seed: int | None = None

    def reset(self, seed: int | None = None) -> None:
        """Start an episode; the same seed gives the same sequence of actions for the same observations."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise InvalidFieldError("seed", seed, "a non-negative integer or None")
        self._seed = None if seed is None else int(seed)
        self._reset(self._seed)

    def act(self, obs: Any, info: Mapping[str, Any] | None = None) -> OperatorAction:
        """The operator's action for observation ``obs`` (``info``: what the environment reported)."""
        out = self._act(obs, {} if info is None else info)
        return self.check(out)

    def check(self, out: OperatorAction) -> OperatorAction:
        """Validate an :class:`OperatorAction` against this operator's action size; return it."""
        if not isinstance(out, OperatorAction):
            raise OperatorActionError(f"{self.name} output", type(out).__name__, "an OperatorAction")
        if out.action.shape != (self.action_dim,):
            raise OperatorActionError(f"{self.name} action", f"shape {out.action.shape}", f"shape ({self.action_dim},)")
        if not np.isfinite(out.action).all():
            raise OperatorActionError(f"{self.name} action", "non-finite values", "finite numbers")
        kp = out.hand_keypoints
        if kp is not None and (kp.shape != (21, 3) or not np.isfinite(kp).all()):
            raise OperatorActionError(f"{self.name} hand_keypoints", f"shape {kp.shape}", "finite (21, 3) [m] or None")
        return out

    @abstractmethod
    def _reset(self, seed: int | None) -> None:
        """Start an episode (the seed is validated)."""

    @abstractmethod
    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        """The raw action; the base class validates it."""


class ActionReplayOperator(Operator):
    """Replays a recorded sequence of actions (and keypoints), for instance an episode's ``action.human``.

    Args:
        actions: (T, D) actions, one per step.
        hand_keypoints: (T, 21, 3) [m] or None; NaN rows (a dataset's missing keypoints) replay as None.

    Asking for step T or later raises :class:`~dexshare.errors.OperatorActionError` (no stale last action).

    """

    name = "action_replay"

    def __init__(self, actions: Any, hand_keypoints: Any | None = None) -> None:
        a = np.asarray(actions, dtype=np.float64)
        if a.ndim != 2 or len(a) == 0:
            raise InvalidFieldError("actions", f"shape {a.shape}", "a (T, D) array with T >= 1")
        if not np.isfinite(a).all():
            raise InvalidFieldError("actions", "non-finite values", "finite numbers")
        super().__init__(a.shape[1])
        self.actions = a
        self.hand_keypoints = None
        if hand_keypoints is not None:
            kp = np.asarray(hand_keypoints, dtype=np.float64)
            if kp.shape == (len(a), 63):
                kp = kp.reshape(len(a), 21, 3)
            if kp.shape != (len(a), 21, 3):
                raise InvalidFieldError("hand_keypoints", f"shape {kp.shape}", f"({len(a)}, 21, 3) or ({len(a)}, 63)")
            self.hand_keypoints = kp
        self._t = 0

    @classmethod
    def from_dataset(cls, dataset: Any, episode: int, column: str = "action.human") -> ActionReplayOperator:
        """Replay ``column`` (and the hand keypoints, if recorded) of one episode of a :class:`DexshareDataset`."""
        cols = [column] + (["observation.hand_keypoints"] if "observation.hand_keypoints" in dataset.features else [])
        data = dataset.episode(episode, cols)
        return cls(data[column], data.get("observation.hand_keypoints"))

    @property
    def horizon(self) -> int:
        """Number of recorded steps."""
        return len(self.actions)

    def _reset(self, seed: int | None) -> None:
        self._t = 0

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        t = self._t
        if t >= len(self.actions):
            raise OperatorActionError(
                "action_replay step", t, f"a step < {len(self.actions)}: the recording has no more actions (reset())"
            )
        self._t += 1
        kp = None
        if self.hand_keypoints is not None and np.isfinite(self.hand_keypoints[t]).all():
            kp = self.hand_keypoints[t]
        return OperatorAction(self.actions[t], kp, {"step": t})


class OperatorWrapper(Operator):
    """An operator that transforms another operator's output; it owns a random stream seeded at reset.

    Args:
        base: the wrapped operator (stepped at every step, whatever the wrapper does).
        seed: seed of the wrapper's own random stream (``reset(seed)`` re-seeds it from ``(seed, reset seed)``).

    """

    def __init__(self, base: Operator, seed: int | None = None) -> None:
        if not isinstance(base, Operator):
            raise InvalidFieldError("base", type(base).__name__, "an Operator")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise InvalidFieldError("seed", seed, "a non-negative integer or None")
        super().__init__(base.action_dim)
        self.base = base
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def _reset(self, seed: int | None) -> None:
        self.base.reset(seed)
        if self.seed is None and seed is None:
            self.rng = np.random.default_rng()  # unseeded: fresh entropy
        else:
            wrapper = 0 if self.seed is None else self.seed + 1
            episode = 0 if seed is None else seed + 1
            self.rng = np.random.default_rng([wrapper, episode])


def _bounds(value: Any, dim: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,) or not np.isfinite(arr).all():
        raise InvalidFieldError(what, value, f"a finite number or a finite ({dim},) array")
    return arr


class NoisyPilot(OperatorWrapper):
    """With probability ``epsilon`` per step, a uniform random action in [low, high] replaces the base action.

    The hand keypoints stay the base operator's (what the camera saw); ``info["random"]`` says whether the
    step's action was replaced. ε = 0 returns the base action exactly.

    Args:
        base: the operator whose actions are corrupted.
        epsilon: probability of a random action, in [0, 1].
        low, high: (D,) bounds of the random action (or scalars for every entry), low <= high.
        seed: the wrapper's random seed.

    """

    name = "noisy_pilot"

    def __init__(self, base: Operator, epsilon: float, low: Any, high: Any, seed: int | None = None) -> None:
        super().__init__(base, seed)
        if isinstance(epsilon, bool) or not isinstance(epsilon, (int, float)) or not 0.0 <= epsilon <= 1.0:
            raise InvalidFieldError("epsilon", epsilon, "a probability in [0, 1]")
        self.epsilon = float(epsilon)
        self.low = _bounds(low, self.action_dim, "low")
        self.high = _bounds(high, self.action_dim, "high")
        if (self.low > self.high).any():
            raise InvalidFieldError("high", high, "entries >= low's")

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        out = self.base.act(obs, info)
        random = bool(self.rng.random() < self.epsilon)
        draw = self.rng.uniform(self.low, self.high)  # drawn every step: the stream does not depend on ε's outcome
        action = draw if random else out.action
        return OperatorAction(action, out.hand_keypoints, {**out.info, "random": random})


class LaggyPilot(OperatorWrapper):
    """With probability ``p`` per step, the previous step's output (action and keypoints) is repeated.

    The first step after a reset always passes the base output through (there is nothing to repeat).
    ``info["repeated"]`` says whether the step repeated; p = 0 returns the base output exactly.

    Args:
        base: the operator that lags.
        p: probability of repeating, in [0, 1].
        seed: the wrapper's random seed.

    """

    name = "laggy_pilot"

    def __init__(self, base: Operator, p: float, seed: int | None = None) -> None:
        super().__init__(base, seed)
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
            raise InvalidFieldError("p", p, "a probability in [0, 1]")
        self.p = float(p)
        self._previous: OperatorAction | None = None

    def _reset(self, seed: int | None) -> None:
        super()._reset(seed)
        self._previous = None

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        out = self.base.act(obs, info)
        coin = bool(self.rng.random() < self.p)
        repeated = coin and self._previous is not None
        if repeated and self._previous is not None:
            prev = self._previous
            result = OperatorAction(prev.action, prev.hand_keypoints, {**out.info, "repeated": True})
        else:
            result = OperatorAction(out.action, out.hand_keypoints, {**out.info, "repeated": False})
        self._previous = result
        return result
