"""``RetargetPipeline``: hand frames -> filtered keypoints -> retargeting -> hand-lost guard -> joints and actions.

Per frame (a :class:`~dexshare.hand.estimator.HandFrame` from any estimator):

1. **hand found**: its keypoints are smoothed by the keypoint filter (One-Euro by default, on the positions in
   the estimator's frame, so that both the hand's shape and its wrist pose are smoothed), retargeted, and the
   joints optionally smoothed again by a joint filter (``joint_filter``); every filter output is a convex
   combination of in-limit joints, so the joints stay inside the limits;
2. **no hand**: the :class:`~dexshare.hand.filters.TrackingGuard` holds the last command, the step says
   ``tracking_lost`` and the wrist delta is zero; the keypoint filter and the retargeter's wrist reference are
   reset, so that on re-acquisition the wrist delta restarts at zero (the robot does not jump by however far
   the hand moved while it was not seen) and the guard blends the joints from the held command to the new one
   over ``blend_frames`` frames.

Before the first hand there is nothing to hold: the step reports the retargeter's start pose (neutral or home)
with ``detected=False`` and ``info["no_hand_yet"] = True``.

Keypoints that are not a hand (all at one point, e.g. all zeros, or a collinear palm:
:func:`~dexshare.hand.keypoints.degenerate_keypoints`) are never retargeted: the frame is handled as one without
a hand and flagged ``info["degenerate"] = True``. Keypoints in the wrong units or whose geometry contradicts
their side raise (:func:`~dexshare.hand.keypoints.check_hand_geometry`, naming the frame).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dexshare.errors import DegenerateKeypointsError, InvalidFieldError, UnknownChoiceError
from dexshare.hand.estimator import HandFrame
from dexshare.hand.filters import LowPassFilter, OneEuroFilter, TrackingGuard
from dexshare.hand.keypoints import HandKeypoints, check_hand_geometry
from dexshare.retarget.base import Retargeter

FILTERS = ("one_euro", "low_pass", "none")


@dataclass(frozen=True)
class PipelineConfig:
    """Filters of a :class:`RetargetPipeline`.

    Attributes:
        keypoint_filter: ``one_euro``, ``low_pass`` or ``none``, on the keypoint positions [m].
        joint_filter: the same choices, on the retargeted joints.
        min_cutoff: One-Euro cut-off at rest [Hz].
        beta: One-Euro speed coefficient (keypoints: [1/m]; joints: [1/rad]).
        d_cutoff: One-Euro cut-off of the speed estimate [Hz].
        alpha: low-pass factor in (0, 1].
        blend_frames: frames over which the guard blends from the held command after a loss.

    """

    keypoint_filter: str = "one_euro"
    joint_filter: str = "none"
    min_cutoff: float = 2.0
    beta: float = 2.0
    d_cutoff: float = 1.0
    alpha: float = 0.5
    blend_frames: int = 5

    def __post_init__(self) -> None:
        for name in ("keypoint_filter", "joint_filter"):
            if getattr(self, name) not in FILTERS:
                raise UnknownChoiceError(name.replace("_", " "), getattr(self, name), FILTERS)
        # Build the filters once to validate their parameters here.
        OneEuroFilter(self.min_cutoff, self.beta, self.d_cutoff)
        LowPassFilter(self.alpha)
        TrackingGuard(self.blend_frames)

    def make_filter(self, kind: str) -> OneEuroFilter | LowPassFilter | None:
        """A fresh filter of ``kind`` with these parameters (``None`` for ``none``)."""
        if kind == "one_euro":
            return OneEuroFilter(self.min_cutoff, self.beta, self.d_cutoff)
        if kind == "low_pass":
            return LowPassFilter(self.alpha)
        return None


@dataclass(frozen=True)
class PipelineStep:
    """One frame through the pipeline.

    Attributes:
        frame: the frame's index in its source.
        timestamp: [s].
        detected: a hand was found in this frame.
        q: (nq,) the joints to command (held when the hand is lost), inside the joint limits.
        action: the action of README "Conventions" (zero wrist delta when held).
        keypoints: (21, 3) the filtered keypoints in the canonical wrist frame [m] that were retargeted, or
            ``None`` when no hand was found.
        T_ref_wrist: (4, 4) their wrist pose in the estimator's frame (``None`` without a hand).
        error: mean per-target retargeting error [m] (``None`` without a hand).
        info: ``tracking_lost``, ``lost_frames``, ``reacquiring``, the retargeter's and estimator's facts.

    """

    frame: int
    timestamp: float
    detected: bool
    q: np.ndarray
    action: np.ndarray
    keypoints: np.ndarray | None
    T_ref_wrist: np.ndarray | None
    error: float | None
    info: dict[str, Any] = field(default_factory=dict)


class RetargetPipeline:
    """Filters, a retargeter and a hand-lost guard in one per-frame step (see the module docstring)."""

    def __init__(self, retargeter: Retargeter, config: PipelineConfig | None = None) -> None:
        self.retargeter = retargeter
        self.config = config or PipelineConfig()
        self.kp_filter = self.config.make_filter(self.config.keypoint_filter)
        self.q_filter = self.config.make_filter(self.config.joint_filter)
        self.guard = TrackingGuard(self.config.blend_frames)
        self._last_t: float | None = None

    def reset(self) -> None:
        """Forget everything (filters, guard, retargeter warm start and wrist reference)."""
        for f in (self.kp_filter, self.q_filter):
            if f is not None:
                f.reset()
        self.guard.reset()
        self.retargeter.reset()
        self._last_t = None

    def _filter_time(self, t: float) -> float:
        # The One-Euro filter needs increasing times; repeated timestamps (an .npy without times, a camera
        # delivering two frames in one clock tick) advance by a microsecond.
        if self._last_t is not None and t <= self._last_t:
            t = self._last_t + 1e-6
        self._last_t = t
        return t

    def step(self, frame: HandFrame) -> PipelineStep:
        """Run one frame; see the module docstring.

        Raises:
            KeypointScaleError: the frame's keypoints are not a hand's size in metres.
            GeometricHandednessError: the frame's keypoints are the other side's hand.

        """
        info: dict[str, Any] = dict(frame.info)
        t = self._filter_time(float(frame.timestamp))
        rt = self.retargeter
        degenerate = False
        if frame.keypoints is not None:
            try:
                check_hand_geometry(frame.keypoints, what=f"frame {frame.index}")
            except DegenerateKeypointsError:
                degenerate = info["degenerate"] = True
        if frame.keypoints is None or degenerate:
            held, ginfo = self.guard.update(None)
            info.update(ginfo)
            for f in (self.kp_filter, self.q_filter):
                if f is not None:
                    f.reset()
            rt.wrist.reset()
            if held is None:
                held = rt.q.copy()
                info["no_hand_yet"] = True
            zero = np.zeros(6)
            return PipelineStep(
                frame.index, frame.timestamp, False, held, rt.action_for(held, zero), None, None, None, info
            )
        kp: HandKeypoints = frame.keypoints
        if self.kp_filter is not None:
            import dataclasses

            kp = dataclasses.replace(kp, positions=self.kp_filter(kp.positions, t))
        wrist_kp = rt._prepare(kp)  # canonical, side-checked (mirrored if asked): what is retargeted
        result = rt._retarget(wrist_kp)
        q = result.q
        if self.q_filter is not None:
            q = self.q_filter(q, t)
        guarded, ginfo = self.guard.update(q)
        q_cmd = q if guarded is None else guarded  # update() with a command always returns one
        if ginfo["reacquiring"] or self.q_filter is not None:
            rt.q = q_cmd.copy()  # warm-start and smooth towards what was commanded
        info.update(result.info)
        info.update(ginfo)
        err = float(np.mean(result.error)) if result.error.size else 0.0
        action = rt.action_for(q_cmd, result.action[:6])
        return PipelineStep(
            frame.index, frame.timestamp, True, q_cmd, action, wrist_kp.positions, wrist_kp.T_ref_wrist, err, info
        )

    def run(self, frames: Iterable[HandFrame], *, overlap: bool = False) -> Iterator[PipelineStep]:
        """Step through a stream of frames, in order.

        With ``overlap=True`` the frames are produced (decoded and estimated) in a background thread, up to
        two ahead, while this thread filters and retargets: MediaPipe's inference runs without the GIL, so the
        retargeting of frame i overlaps the estimation of frame i + 1. Results and their order are the same. A
        stream produced in the background already (it has ``next_frame(timeout)``, as
        :class:`~dexshare.hand.mediapipe_estimator.PipelinedFrames`) overlaps by itself: no thread is added.
        """
        if not overlap or callable(getattr(frames, "next_frame", None)):
            for frame in frames:
                yield self.step(frame)
            return
        from dexshare.hand._threads import Prefetch

        ahead = Prefetch(iter(frames), 2, name="dexshare-estimate")
        try:
            for frame in ahead:
                yield self.step(frame)
        finally:
            ahead.close()


def keypoint_frames(
    keypoints: np.ndarray, *, side: str = "right", fps: float = 30.0, frame: str = "wrist"
) -> Iterator[HandFrame]:
    """Frames of an (N, 21, 3) keypoint array (e.g. a memory-mapped ``.npy``), timestamps ``i / fps``.

    A frame whose keypoints are all NaN is a frame without a hand; any other non-finite value raises
    :class:`~dexshare.errors.InvalidKeypointsError` (naming the frame).
    """
    from dexshare.errors import InvalidKeypointsError

    arr = keypoints
    if arr.ndim != 3 or arr.shape[1:] != (21, 3):
        raise InvalidKeypointsError(f"keypoint array: expected shape (N, 21, 3) [m], got {arr.shape}")
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidFieldError("fps", fps, "a positive frame rate [Hz]")
    for i in range(arr.shape[0]):
        pts = np.asarray(arr[i], dtype=float)
        if np.all(np.isnan(pts)):
            yield HandFrame(i, i / fps, None, {"source": "npy"})
            continue
        try:
            kp = HandKeypoints(pts, frame=frame, side=side, timestamp=i / fps)  # type: ignore[arg-type]
        except InvalidKeypointsError as exc:
            raise InvalidKeypointsError(f"frame {i}: {exc}") from None
        yield HandFrame(i, i / fps, kp, {"source": "npy"})
