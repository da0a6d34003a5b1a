"""``HandActionStream``: hand frames -> retargeted action, optionally shared with an agent, one action per call.

The teleoperation loop without a task: what a device driver needs (the LeRobot teleoperator in
``integrations/lerobot/`` is a thin wrapper around it). Each :meth:`HandActionStream.step` takes the next frame of
the source (estimated in a background thread while the previous frame is retargeted), retargets it through a
:class:`~dexshare.retarget.pipeline.RetargetPipeline` (One-Euro filter, tracking guard) and, with an agent, blends
it with the agent's action for the robot's current state at the effective γ.

**No jumps.**

- *Hand lost* (or the source ended): the last command sent is held, with a zero wrist delta; the agent is not
  consulted; ``info["tracking_lost"]`` (``info["source_ended"]``) says so. Before the first hand the held command
  is ``initial_tail`` (the robot's own start command) or the retargeter's start pose.
- *Entering or leaving shared control*: the effective γ follows the requested one (a fixed value, typed commands,
  the adaptive ratio) at most ``gamma_rate`` per second, so the command changes by at most
  ``gamma_rate / control_hz`` x |a_agent - a_h| per step from a change of γ.
- *Hand found again after a hold of a shared command*: the joint part moves from the held command to the live one
  over ``rejoin_frames`` frames.

**γ = 0 is the human alone, bit for bit**: while the effective γ is 0 the action is the pipeline's ``a_h``
itself (a stateful agent is still given the state, its blend discarded), so a stream with an agent at γ = 0 gives
the same actions as one without an agent.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, TeleopError

if TYPE_CHECKING:
    from dexshare.blend import Blender, ControlRatio
    from dexshare.hand.estimator import HandFrame
    from dexshare.retarget.pipeline import PipelineStep, RetargetPipeline
    from dexshare.robot.model import RobotModel


def action_layout(robot: RobotModel) -> tuple[tuple[str, int], ...]:
    """``(name, size)`` segments of the robot's action: ``dp`` (3), ``dr`` (3), ``q_fingers`` (nq) or ``width`` (1).

    The same layout as a simulated task's ``spec.action_layout`` for that robot (README "Conventions").
    """
    tail = ("q_fingers", robot.nq) if robot.kind == "hand" else ("width", 1)
    return (("dp", 3), ("dr", 3), tail)


def feature_names(layout: Iterable[tuple[str, int]]) -> tuple[str, ...]:
    """Flat names of a layout: ``name[i]`` for a segment of size > 1, ``name`` for size 1 (as dexshare datasets)."""
    return tuple(f"{n}[{i}]" if s > 1 else n for n, s in layout for i in range(s))


@dataclass(frozen=True)
class StreamConfig:
    """Options of a :class:`HandActionStream`.

    Attributes:
        control_hz: the rate :meth:`HandActionStream.step` is called at [Hz] (the γ ramp is per second).
        gamma_rate: the largest change of the effective γ per second (inf: γ changes at once).
        rejoin_frames: frames over which the joints move from a held shared command to the live one.
        overlap: estimate the next frame in a background thread while this one is retargeted.

    """

    control_hz: float = 30.0
    gamma_rate: float = 2.0
    rejoin_frames: int = 5
    overlap: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.control_hz, (int, float)) and math.isfinite(self.control_hz) and self.control_hz > 0):
            raise InvalidFieldError("control_hz", self.control_hz, "a positive rate [Hz]")
        if not (isinstance(self.gamma_rate, (int, float)) and self.gamma_rate > 0):
            raise InvalidFieldError("gamma_rate", self.gamma_rate, "a positive rate [1/s] (inf: no ramp)")
        if isinstance(self.rejoin_frames, bool) or not isinstance(self.rejoin_frames, int) or self.rejoin_frames < 1:
            raise InvalidFieldError("rejoin_frames", self.rejoin_frames, "an integer >= 1")


@dataclass(frozen=True)
class StreamStep:
    """One action of the stream.

    Attributes:
        frame: the frame's index in its source (-1 once the source has ended).
        timestamp: [s] of the frame in its source.
        detected: a hand was found in the frame.
        held: the last command was held (no hand, none seen yet, or the source ended).
        action: (D,) the command to send (the shared action).
        a_h: (D,) the human's retargeted action for this frame.
        gamma: the effective γ of ``action`` (0 when held).
        gamma_requested: what the control ratio asked for.
        keypoints: (21, 3) filtered canonical-wrist-frame keypoints [m], or ``None``.
        info: ``tracking_lost``, ``no_hand_yet``, ``source_ended``, ``rejoining``, the pipeline's facts.

    """

    frame: int
    timestamp: float
    detected: bool
    held: bool
    action: np.ndarray
    a_h: np.ndarray
    gamma: float
    gamma_requested: float
    keypoints: np.ndarray | None
    info: dict[str, Any] = field(default_factory=dict)


class HandActionStream:
    """Frames -> retargeted (and shared) actions, one per :meth:`step` (see the module docstring).

    Args:
        frames: a :class:`~dexshare.hand.estimator.HandEstimator` (its ``frames()``) or any iterable of
            :class:`~dexshare.hand.estimator.HandFrame`.
        pipeline: the retargeting pipeline of the robot.
        blender: mixes a_h with the agent's action (``None``: the human alone).
        ratio: the control-ratio policy (``None``: γ = 0).
        initial_tail: the joint part of the command before the first hand (default: the retargeter's start pose).
        config: :class:`StreamConfig`.

    """

    def __init__(
        self,
        frames: Iterable[HandFrame] | Any,
        pipeline: RetargetPipeline,
        *,
        blender: Blender | None = None,
        ratio: ControlRatio | None = None,
        initial_tail: np.ndarray | None = None,
        config: StreamConfig | None = None,
    ) -> None:
        self.config = config or StreamConfig()
        self.pipeline = pipeline
        self.blender = blender
        self.ratio = ratio
        self.initial_tail = None if initial_tail is None else np.asarray(initial_tail, dtype=float).copy()
        source = frames.frames() if hasattr(frames, "frames") else iter(frames)
        self._steps: Iterator[PipelineStep] = pipeline.run(source, overlap=self.config.overlap)
        self._g = 0.0
        self._last: np.ndarray | None = None
        self._last_gamma = 0.0
        self._held_from: np.ndarray | None = None
        self._rejoin = 0
        self._ended = False
        self.frames = 0

    @property
    def stateful_agent(self) -> bool:
        """Whether the agent keeps a state history (it is given every step's state)."""
        return bool(getattr(getattr(self.blender, "agent", None), "stateful", False))

    def step(self, state: np.ndarray | None = None) -> StreamStep:
        """The next action, for the robot's current ``state`` (needed only while an agent shares control).

        Raises:
            TeleopError: γ > 0 is requested with an agent but no ``state`` is given.

        """
        st = None if self._ended else next(self._steps, None)
        if st is None:
            self._ended = True
            return self._hold(None, {"source_ended": True})
        self.frames += 1
        a_h = np.asarray(st.action, dtype=float)
        info: dict[str, Any] = {k: st.info[k] for k in ("tracking_lost", "lost_frames", "reacquiring") if k in st.info}
        if not st.detected:
            if st.info.get("no_hand_yet"):
                info["no_hand_yet"] = True
                if self.initial_tail is not None:
                    a_h = np.concatenate([np.zeros(6), self.initial_tail])
            if self.stateful_agent and state is not None:
                self.blender.blend(a_h, state, 0.0)  # type: ignore[union-attr]  # keeps the history consecutive
            return self._hold(st, info, a_h)
        g_req = float(self.ratio.gamma) if self.ratio is not None else 0.0
        step = self.config.gamma_rate / self.config.control_hz
        self._g = min(g_req, self._g + step) if g_req >= self._g else max(g_req, self._g - step)
        if self._g > 0.0 and self.blender is not None:
            if state is None:
                raise TeleopError(
                    "gamma > 0 needs the robot's state for the agent; valid: give step(state), or in LeRobot the "
                    "dexshare_sim robot (its link), or gamma 0"
                )
            res = self.blender.blend(a_h, state, self._g)
            a_s = np.asarray(res.action, dtype=float)
            info.update({k: v for k, v in res.info.items() if k in ("k", "K", "human_out_of_range", "agent_used")})
        else:
            if self.stateful_agent and state is not None:
                self.blender.blend(a_h, state, 0.0)  # type: ignore[union-attr]
            a_s = a_h.copy()
        if self._rejoin and self._held_from is not None:
            k = self.config.rejoin_frames - self._rejoin + 1
            w = k / self.config.rejoin_frames
            a_s = a_s.copy()
            a_s[6:] = self._held_from + w * (a_s[6:] - self._held_from)
            info["rejoining"] = True
            self._rejoin -= 1
        if self.ratio is not None:
            self.ratio.update(a_h, a_s)
        self._last, self._last_gamma = a_s.copy(), self._g
        return StreamStep(int(st.frame), float(st.timestamp), True, False, a_s, a_h, self._g, g_req,
                          None if st.keypoints is None else np.asarray(st.keypoints, dtype=float), info)  # fmt: skip

    def _hold(self, st: PipelineStep | None, info: dict[str, Any], a_h: np.ndarray | None = None) -> StreamStep:
        """The last command sent with a zero wrist delta (or ``a_h`` before any command); the agent not consulted."""
        if self._last is not None:
            held = np.concatenate([np.zeros(6), self._last[6:]])
        elif a_h is not None:
            held = a_h.copy()
        else:
            raise TeleopError("the source ended before its first frame; valid: a source that delivers frames")
        if self._last_gamma > 0.0:  # a shared command is held: move back from it when the hand returns
            self._held_from, self._rejoin = held[6:].copy(), self.config.rejoin_frames
        self._last = held.copy()
        g_req = float(self.ratio.gamma) if self.ratio is not None else 0.0
        a = held if a_h is None else a_h
        return StreamStep(-1 if st is None else int(st.frame), -1.0 if st is None else float(st.timestamp), False,
                          True, held, a, 0.0, g_req, None, info)  # fmt: skip

    def close(self) -> None:
        """Stop the estimation thread."""
        close = getattr(self._steps, "close", None)
        if close is not None:
            close()
