"""``FrameFeed``: the live loop's frames, from a source running in its own thread, on time and in order.

The source (a :class:`~dexshare.hand.estimator.HandEstimator`'s ``frames()``, or any iterator of
:class:`~dexshare.hand.estimator.HandFrame`) is iterated in a background thread, one frame ahead, so that the
estimator works on frame i + 1 while the loop retargets, blends, simulates and records frame i. A stream that is
produced in the background already (it has ``next_frame(timeout)``, as
:class:`~dexshare.hand.mediapipe_estimator.PipelinedFrames`) is taken from directly: a further thread would only
add a hand-off, and one more thread waiting for the GIL. The loop takes
each frame as soon as it is ready; two kinds of bad input never stop it:

- **a stalled source** (no frame for ``stall_after`` seconds: a camera that froze, an estimator that hangs): the
  feed hands out a *hold frame*, one per control period for as long as the stall lasts, so that the loop keeps
  its rate. The clock starts at the first frame: before it the source is starting (a model loading, a camera
  opening), and the loop waits;
- **a frame out of order** (its timestamp is not after the last frame's): it is not used; a hold frame is
  handed out in its place.

A hold frame is a frame without a hand (``keypoints=None``, ``index=-1``, ``info["event"]`` naming why): the
retargeting pipeline's tracking guard holds the last command for it, as for a lost hand, and the session executes
it without the agent. Each is counted in :attr:`FrameFeed.events`. ``pipelined=False`` iterates the source in the
loop's thread instead (no stall can then be detected: the loop waits): the sequential reference.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

from dexshare.errors import InvalidFieldError
from dexshare.hand.estimator import HandFrame

STALLED = "stalled"
OUT_OF_ORDER = "out_of_order"
EVENTS = (STALLED, OUT_OF_ORDER)


class FrameFeed:
    """The loop's frames (see the module docstring).

    Args:
        frames: the source's frames.
        control_hz: the loop's rate [Hz]: the period of the hold frames during a stall.
        stall_after: [s] without a frame before the first hold frame (> one control period).
        pipelined: iterate ``frames`` in a background thread (``False``: in the caller's thread).

    Raises:
        InvalidFieldError: ``control_hz`` is not a positive rate, or ``stall_after`` is not above one period.

    """

    def __init__(
        self, frames: Iterator[HandFrame], control_hz: float, stall_after: float, pipelined: bool = True
    ) -> None:
        if not (math.isfinite(control_hz) and control_hz > 0):
            raise InvalidFieldError("control_hz", control_hz, "a positive rate [Hz]")
        if not (math.isfinite(stall_after) and stall_after > 1.0 / control_hz):
            raise InvalidFieldError(
                "stall_after", stall_after, f"a time [s] above one control period ({1 / control_hz:.4f} s)"
            )
        self.period = 1.0 / control_hz
        self.stall_after = float(stall_after)
        self.events = dict.fromkeys(EVENTS, 0)
        self._frames = frames
        self._ahead: Any = None
        self._poll: Any = None
        if pipelined and callable(getattr(frames, "next_frame", None)):
            self._poll = frames.next_frame  # type: ignore[attr-defined]
        elif pipelined:
            from dexshare.hand._threads import Prefetch

            self._ahead = Prefetch(frames, 1, name="dexshare-teleop-source")
            self._poll = self._get
        self._last_t: float | None = None
        self._hold_t = 0.0
        self._last_at = time.monotonic()
        self._stalled = False

    def __iter__(self) -> Iterator[HandFrame]:
        return self

    def __next__(self) -> HandFrame:
        if self._poll is None:
            frame = next(self._frames)
        else:
            wait = (self.period if self._stalled else self.stall_after) - (time.monotonic() - self._last_at)
            frame = self._poll(None if self._last_t is None else max(wait, 0.0))
            if frame is None:
                self._stalled = True
                self._last_at = time.monotonic()
                return self._hold(STALLED)
        self._stalled = False
        self._last_at = time.monotonic()
        t = float(frame.timestamp)
        if self._last_t is not None and not t > self._last_t:
            return self._hold(OUT_OF_ORDER, {"timestamp": t, "previous": self._last_t, "source_index": frame.index})
        self._last_t = t
        return frame

    def _get(self, timeout: float) -> HandFrame | None:
        ok, frame = self._ahead.get(timeout)
        return frame if ok else None

    def _hold(self, event: str, info: dict[str, Any] | None = None) -> HandFrame:
        self.events[event] += 1
        self._hold_t = t = max(self._hold_t, self._last_t if self._last_t is not None else 0.0) + self.period
        return HandFrame(-1, t, None, {"event": event, **(info or {})})

    def close(self) -> None:
        """Stop the source's thread and close the source's iterator."""
        if self._ahead is not None:
            self._ahead.close()
        else:  # iterated here, or produced in the background by the source's own threads
            close = getattr(self._frames, "close", None)
            if close is not None:
                close()


def describe_source(source: Any) -> str:
    """The source's class name, with its location (a file, a camera) where it has one."""
    inner = getattr(source, "estimator", source)  # a wrapper around an estimator names the estimator
    loc = getattr(inner, "source", None)
    return f"{type(inner).__name__}({loc})" if loc is not None else type(inner).__name__


def index_ranges(indices: list[int]) -> list[list[int]]:
    """[[first, last], ...] runs of consecutive indices (compact for the episode's JSON)."""
    runs: list[list[int]] = []
    for i in indices:
        if runs and runs[-1][1] == i - 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return runs
