"""Two more operators: a learned proxy of a human (:class:`BCProxyOperator`) and a recording (:class:`ReplayOperator`).

- :class:`BCProxyOperator` wraps any agent with ``act(state)`` (a :class:`~dexshare.agents.BCAgent` trained on a
  few demonstrations is the method's proxy for a human operator). :meth:`BCProxyOperator.train` collects those
  demonstrations with an operator (by default a :class:`~dexshare.operators.human.SimulatedHuman`), keeps the
  successful ones and fits the agent on ``(obs, a_h)``.
- :class:`ReplayOperator` replays a recorded stream of hand keypoints through the SDK's retargeter: a
  ``.npy`` array (N, 21, 3) / (N, 63) of canonical-wrist-frame keypoints (no wrist pose: ``dp = dr = 0``), or a
  video through the :class:`~dexshare.hand.mediapipe_estimator.MediaPipeHandEstimator` (camera-frame keypoints:
  the wrist delta comes from the estimated wrist pose, rotated into the world by ``R_world_camera``). The
  stream is resampled to the control rate (the latest frame at or before each control tick); frames without a
  hand are held by a :class:`~dexshare.hand.filters.TrackingGuard` (``dp = dr = 0``, flagged). Asking past the
  recording's end raises :class:`~dexshare.errors.ReplayError` (no stale last action).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, ReplayError
from dexshare.operators.base import Operator, OperatorAction

if TYPE_CHECKING:
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget.base import Retargeter
    from dexshare.sim.base import Task

__all__ = ["BCProxyOperator", "ReplayOperator"]


class BCProxyOperator(Operator):
    """A learned policy standing in for the human: ``a_h = agent.act(obs)``.

    Args:
        agent: any object with ``act(state, rng=..., deterministic=...)`` (the :class:`~dexshare.agents.Agent`
            API) or ``act(state)``; fitted, with ``action_dim`` if it has one.
        action_dim: D; default the agent's ``action_dim``.
        deterministic: ask a stochastic agent for its deterministic action.
        seed: seed of the sampling stream (``reset(seed)`` mixes in the episode seed).

    The proxy sees only ``obs`` (no hand): ``hand_keypoints`` is None and ``info["proxy"]`` is the agent's kind.

    """

    name = "proxy"

    def __init__(self, agent: Any, action_dim: int | None = None, *, deterministic: bool = True, seed: int = 0) -> None:
        if not callable(getattr(agent, "act", None)):
            raise InvalidFieldError("agent", type(agent).__name__, "an agent with act(state) (e.g. a fitted BCAgent)")
        dim = action_dim if action_dim is not None else getattr(agent, "action_dim", None)
        if dim is None:
            raise InvalidFieldError("action_dim", None, "the action size D (the agent has no action_dim: not fitted?)")
        super().__init__(int(dim))
        self.agent = agent
        self.deterministic = bool(deterministic)
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        self._t = 0

    def _reset(self, seed: int | None) -> None:
        self.rng = np.random.default_rng([self.seed, 0 if seed is None else seed + 1])
        reset = getattr(self.agent, "reset", None)
        if callable(reset):
            reset()
        self._t = 0

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        state = np.asarray(obs, dtype=np.float64)
        try:
            action = self.agent.act(state, rng=self.rng, deterministic=self.deterministic)
        except TypeError:  # a plain act(state)
            action = self.agent.act(state)
        out = OperatorAction(np.asarray(action, dtype=np.float64), None, {"proxy": self._kind(), "step": self._t})
        self._t += 1
        return out

    def _kind(self) -> str:
        return str(getattr(self.agent, "kind", type(self.agent).__name__))

    @classmethod
    def train(
        cls,
        task: Task | str,
        *,
        episodes: int = 5,
        operator: Operator | None = None,
        agent: Any = None,
        steps: int = 2000,
        seed: int = 0,
        max_attempts: int | None = None,
    ) -> tuple[BCProxyOperator, dict[str, Any]]:
        """Collect ``episodes`` successful demonstrations with ``operator`` and fit ``agent`` on ``(obs, a_h)``.

        Args:
            task: the task (or its name).
            episodes: successful demonstrations to keep.
            operator: who demonstrates (default: ``SimulatedHuman(task, "expert", noise="calibrated")``).
            agent: an unfitted agent with ``fit(states, actions, episode_ends, steps=..., seed=...)``
                (default: a :class:`~dexshare.agents.BCAgent`).
            steps: optimisation steps of the fit.
            seed: seeds of the demonstrations are ``seed, seed + 1, ...``; also the fit's seed.
            max_attempts: give up after this many episodes (default ``4 * episodes``).

        Returns:
            The proxy operator and a report: ``attempts``, ``successes``, ``samples``, ``fit`` (loss first / last).

        Raises:
            ReplayError: fewer than ``episodes`` successes within ``max_attempts``.

        """
        from dexshare.sim import make

        if isinstance(task, str):
            task = make(task)
        if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
            raise InvalidFieldError("episodes", episodes, "an integer >= 1")
        if operator is None:
            from dexshare.operators.human import SimulatedHuman

            operator = SimulatedHuman(task, "expert", noise="calibrated", seed=seed)
        if agent is None:
            from dexshare.agents import BCAgent, BCConfig

            agent = BCAgent(BCConfig(steps=steps, seed=seed))
        limit = 4 * episodes if max_attempts is None else int(max_attempts)
        states: list[np.ndarray] = []
        actions: list[np.ndarray] = []
        ends: list[int] = []
        attempts = 0
        while len(ends) < episodes and attempts < limit:
            ep_seed = seed + attempts
            attempts += 1
            obs, info = task.reset(seed=ep_seed)
            operator.reset(ep_seed)
            s_ep, a_ep = [], []
            while True:
                a = operator.act(obs, info).action
                s_ep.append(np.asarray(obs, dtype=np.float64))
                a_ep.append(a)
                obs, _, terminated, truncated, info = task.step(a)
                if terminated or truncated:
                    break
            if info["success"]:
                states += s_ep
                actions += a_ep
                ends.append(len(states))
        if len(ends) < episodes:
            raise ReplayError(
                f"only {len(ends)} of {attempts} demonstrations of {task.spec.name!r} succeeded; needed {episodes} "
                "(valid: more max_attempts, fewer episodes, or a more skilled operator)"
            )
        result = agent.fit(np.stack(states), np.stack(actions), np.array(ends), steps=steps, seed=seed)
        report = {
            "task": task.spec.name,
            "attempts": attempts,
            "successes": len(ends),
            "samples": len(states),
            "fit": {"loss_first": float(result.loss_first), "loss_last": float(result.loss_last)},
        }
        return cls(agent, task.spec.action_size, seed=seed), report


class ReplayOperator(Operator):
    """A recorded keypoint stream (array, ``.npy`` file or video) retargeted into actions (see the module docstring).

    Args:
        source: (N, 21, 3) / (N, 63) canonical-wrist-frame keypoints [m] (an array or a ``.npy`` path, NaN rows
            = no hand), a video path (through the MediaPipe estimator), or a sequence of
            :class:`~dexshare.hand.keypoints.HandKeypoints` / None.
        robot: the robot to retarget for (a robot name, or a task whose ``spec.robot`` is used).
        fps: the recording's frame rate [Hz] (a video's own rate is used for a video).
        control_hz: the rate :meth:`act` is called at [Hz].
        R_world_camera: (3, 3) camera-to-world rotation of the wrist deltas (video / camera-frame keypoints).
        side: the hand recorded (array sources); a hand of the other side than the robot is mirrored.
        estimator_options: keyword options of the MediaPipe estimator (e.g. ``model_path``) for a video.

    """

    name = "replay"

    def __init__(
        self,
        source: Any,
        robot: str | Task = "allegro_right",
        *,
        fps: float = 30.0,
        control_hz: float = 20.0,
        R_world_camera: Any = None,
        side: str = "right",
        blend_frames: int = 3,
        estimator_options: Mapping[str, Any] | None = None,
    ) -> None:
        from dexshare.hand.filters import TrackingGuard

        for what, value in (("fps", fps), ("control_hz", control_hz)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (np.isfinite(value) and value > 0):
                raise InvalidFieldError(what, value, "a positive rate [Hz]")
        robot_name = robot if isinstance(robot, str) else robot.spec.robot
        self.frames, self.fps, self.source_kind = self._load(source, float(fps), side, dict(estimator_options or {}))
        if not self.frames:
            raise ReplayError("the recording has no frames; valid: at least one frame")
        R = np.eye(3) if R_world_camera is None else np.asarray(R_world_camera, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise InvalidFieldError("R_world_camera", R_world_camera, "a (3, 3) rotation matrix")
        self.robot_name, self.R_world_camera = robot_name, R
        self.retargeter = self._make_retargeter()
        self.control_hz = float(control_hz)
        self.guard = TrackingGuard(blend_frames)
        tail = self.retargeter.hold().action[6:]
        super().__init__(6 + tail.size)
        self._t = 0

    def _make_retargeter(self) -> Retargeter:
        from dexshare.retarget import load_retargeter
        from dexshare.retarget.wrist import WristDelta

        retargeter = load_retargeter(self.robot_name, mirror=True)
        retargeter.wrist = WristDelta(R_world_ref=self.R_world_camera)
        return retargeter

    @staticmethod
    def _load(
        source: Any, fps: float, side: str, options: dict[str, Any]
    ) -> tuple[list[HandKeypoints | None], float, str]:
        from dexshare.hand.keypoints import HandKeypoints

        if isinstance(source, (str, os.PathLike)):
            path = Path(source)
            if not path.is_file():
                raise ReplayError(f"{path}: no such file; valid sources: a .npy keypoint array or a video file")
            if path.suffix.lower() == ".npy":
                return ReplayOperator._from_array(np.load(path, allow_pickle=False), side), fps, "npy"
            from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator

            est = MediaPipeHandEstimator(path, **options)
            try:
                frames = list(est.frames())
            finally:
                est.close()
            rate = fps
            if len(frames) > 1:
                rate = (len(frames) - 1) / max(frames[-1].timestamp - frames[0].timestamp, 1e-9)
            return [f.keypoints for f in frames], float(rate), "video"
        if isinstance(source, Sequence) and not isinstance(source, np.ndarray) and source:
            if all(k is None or isinstance(k, HandKeypoints) for k in source):
                return list(source), fps, "keypoints"
        return ReplayOperator._from_array(source, side), fps, "array"

    @staticmethod
    def _from_array(array: Any, side: str) -> list[HandKeypoints | None]:
        from dexshare.hand.keypoints import HandKeypoints

        try:
            kp = np.asarray(array, dtype=np.float64)
        except (TypeError, ValueError):
            raise ReplayError(f"source of type {type(array).__name__} is not a keypoint array") from None
        if kp.ndim == 2 and kp.shape[1] == 63:
            kp = kp.reshape(len(kp), 21, 3)
        if kp.ndim != 3 or kp.shape[1:] != (21, 3):
            raise ReplayError(f"keypoints of shape {kp.shape}; valid shapes: (N, 21, 3) or (N, 63) [m]")
        return [HandKeypoints(k, side=side) if np.isfinite(k).all() else None for k in kp]  # type: ignore[arg-type]

    @property
    def horizon(self) -> int:
        """Control steps the recording lasts."""
        return int(np.floor((len(self.frames) - 1) * self.control_hz / self.fps + 1e-9)) + 1

    def _reset(self, seed: int | None) -> None:
        self.retargeter = self._make_retargeter()  # fresh: its solver carries state that reset() does not clear
        self.guard.reset()
        self._t = 0

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        t = self._t
        if t >= self.horizon:
            raise ReplayError(f"replay step {t}: the recording has {self.horizon} control steps; call reset()")
        index = min(int(np.floor(t * self.fps / self.control_hz + 1e-9)), len(self.frames) - 1)
        kp = self.frames[index]
        out: dict[str, Any] = {"step": t, "frame": index, "source": self.source_kind}
        if kp is None:
            self.retargeter.wrist.reset()  # re-acquisition without a jump
            tail, guard = self.guard.update(None)
            if tail is None:
                tail = self.retargeter.hold().action[6:]
                out["no_frame_yet"] = True
            action, seen = np.concatenate([np.zeros(6), tail]), None
        else:
            res = self.retargeter.retarget(kp)
            held, guard = self.guard.update(res.action[6:])
            tail = res.action[6:] if held is None else held
            action, seen = np.concatenate([res.action[:6], tail]), kp.to_wrist().as_side(self.retargeter.side).positions
            out["retarget_error_m"] = float(np.mean(res.error)) if res.error.size else 0.0
        out.update(guard)
        self._t += 1
        return OperatorAction(action, seen, out)
