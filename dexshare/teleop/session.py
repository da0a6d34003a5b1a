"""``TeleopSession``: the live loop, frames -> estimator -> retarget -> blend -> MuJoCo -> meshcat -> dataset.

One camera frame is one control step (the task runs at the source's frame rate, see :func:`make_teleop_task`)::

    frame = next(source)                           # a HandFrame (MediaPipe on a video / camera, or any estimator)
    st    = pipeline.step(frame)                   # filtered keypoints -> retargeted q, a_h; TrackingGuard on loss
    γ     = ratio.gamma                            # LiveRatio: changed while running (typed commands)
    a_s   = blender.blend(a_h, obs, γ).action      # IdentityBlender (human alone) or the agent's blender
    obs, ..., info = task.step(a_s)
    view.update(q_human=st.q, q_shared=a_s fingers, keypoints, T_world_wrist=human-only pose, ..., objects)
    recorder.add_frame(observation.state=obs before the step, action=a_s, action.human=a_h, gamma=γ_eff, ...)

**Hand lost.** On a frame without a hand the pipeline's :class:`~dexshare.hand.filters.TrackingGuard` holds the
last finger command with a zero wrist delta; the session then executes that held action *as is*: the agent is not
consulted (γ_eff = 0 for the frame), so nothing moves the robot while the operator is not seen. Before the first
hand the held command is the task's own (its reset fingers). Such frames are recorded with
``observation.hand_keypoints`` = NaN and ``teleop.tracking_lost`` = 1, and counted in the episode's ``extra``.

An agent that keeps a state history (``agent.stateful``: a DiffusionAgent with ``obs_horizon`` > 1, BC-RNN)
is still fed every control step's state on those frames, by a blend at γ = 0 whose result (a_h exactly) is
discarded: its history stays the episode's consecutive states, as in the simulated loop, instead of skipping
the frames without a hand.

**Ctrl-C.** A first SIGINT (Ctrl-C) during :meth:`TeleopSession.run` ends the episode after the current frame
and commits it as unsuccessful (``stopped_by = "interrupt"``, ``extra["interrupted"] = True``); a second one
interrupts at once and the episode being recorded is dropped (``TeleopResult.info["dropped_frames"]`` says how
many frames). Committed episodes are never lost.

**Clipping.** The task clips out-of-bound actions (docs/sim.md); a clipped frame is recorded with
``teleop.clipped`` = 1 and the parts are counted in the episode's ``extra["clipped"]``: the recorded ``action``
is the one sent, before the task's clipping.

**Wrists in the view.** The cyan hand is the simulated wrist (``info["T_world_wrist"]``); the white hand is the
human-only command, the operator's deltas ``a_h[:6]`` integrated from the task's initial commanded pose (with
γ = 0 the two differ only by clipping and tracking lag).

**Pipelined.** The source runs in its own threads (MediaPipe's decode and inference threads, or one of
:class:`~dexshare.teleop.feed.FrameFeed`'s for another source), concurrently with the stages of the previous
frame; a stalled source or a frame out of order gives a hold frame (the last command held, counted in
``TeleopResult.info["events"]``), so the loop keeps its rate. ``TeleopStep.latency_s`` is the time from
the frame's capture (``frame.info["captured_s"]``, ``time.monotonic()``) to the command sent to the task.

**Camera to world.** The retargeter rotates the camera-frame wrist deltas into the world by
``TeleopConfig.R_world_camera``; the default :data:`FRONT_CAMERA` is a webcam facing the operator: moving the
hand right in the image moves the robot along world +x, away from the camera along +y, up along +z.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError, TeleopError
from dexshare.teleop.feed import FrameFeed, describe_source, index_ranges

if TYPE_CHECKING:
    from dexshare.blend import Blender, ControlRatio
    from dexshare.datasets.writer import DatasetWriter, EpisodeInfo
    from dexshare.hand.estimator import HandFrame
    from dexshare.retarget.pipeline import PipelineStep, RetargetPipeline
    from dexshare.robot.model import RobotModel
    from dexshare.sim.base import Task
    from dexshare.teleop.control import SoftInterrupt
    from dexshare.teleop.viewer import AsyncView
    from dexshare.viz.objects import ObjectTracker
    from dexshare.viz.view import HandView

#: R_world_camera of a webcam facing the operator (camera x right, y down, z forward): image right -> world +x,
#: depth (away from the camera) -> world +y, image up -> world +z.
FRONT_CAMERA: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0))
#: Extra per-frame features of a teleoperation dataset (besides :func:`~dexshare.learn.dexshare_features`).
TRACKING_LOST = "teleop.tracking_lost"
CLIPPED = "teleop.clipped"
STAGES = ("source", "retarget", "blend", "sim", "view", "record")


@dataclass(frozen=True)
class TeleopConfig:
    """Options of a :class:`TeleopSession`.

    Attributes:
        R_world_camera: (3, 3) rotation of the camera in the world, applied to the wrist deltas (default
            :data:`FRONT_CAMERA`); used only when the session builds its own retargeting pipeline.
        translation_scale: robot metres per human metre of wrist motion (own pipeline only).
        retarget_method: the retargeting method (``None``: the robot kind's default; own pipeline only).
        seed: the task's reset seed.
        end_on_success: end the episode as soon as the task succeeds.
        max_frames: stop after this many frames (``None``: until the source ends or ``stop()``).
        view_every: hand every n-th frame to the view (1 = every frame).
        async_view: draw in a thread, newest frame first (:class:`~dexshare.teleop.viewer.AsyncView`), so that
            the viewer does not slow the loop down; frames it could not draw in time are counted, not queued.
        operator: the operator name stored with the episode.
        pipelined: take the frames from the source running in its own thread
            (:class:`~dexshare.teleop.feed.FrameFeed`); ``False``: in the loop's thread, one after the other.
        stall_after: [s] without a frame before the loop steps on with the held command (pipelined only).

    """

    R_world_camera: tuple[tuple[float, float, float], ...] = FRONT_CAMERA
    translation_scale: float = 1.0
    retarget_method: str | None = None
    seed: int = 0
    end_on_success: bool = True
    max_frames: int | None = None
    view_every: int = 1
    async_view: bool = True
    operator: str = "teleop"
    pipelined: bool = True
    stall_after: float = 0.25

    def __post_init__(self) -> None:
        R = np.asarray(self.R_world_camera, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise InvalidFieldError("R_world_camera", self.R_world_camera, "a 3x3 proper rotation matrix")
        if not (math.isfinite(self.translation_scale) and self.translation_scale > 0):
            raise InvalidFieldError("translation_scale", self.translation_scale, "a positive scale")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise InvalidFieldError("seed", self.seed, "an integer")
        if self.max_frames is not None and (
            isinstance(self.max_frames, bool) or not isinstance(self.max_frames, int) or self.max_frames < 1
        ):
            raise InvalidFieldError("max_frames", self.max_frames, "None or an integer >= 1")
        if isinstance(self.view_every, bool) or not isinstance(self.view_every, int) or self.view_every < 1:
            raise InvalidFieldError("view_every", self.view_every, "an integer >= 1")
        if not self.operator:
            raise InvalidFieldError("operator", self.operator, "a non-empty name")
        if not (
            isinstance(self.stall_after, (int, float)) and math.isfinite(self.stall_after) and self.stall_after > 0
        ):
            raise InvalidFieldError("stall_after", self.stall_after, "a positive time [s]")


@dataclass(frozen=True)
class TeleopStep:
    """One frame through the loop.

    Attributes:
        frame: the frame's index in its source.
        timestamp: [s] of the frame in its source.
        detected: a hand was found in the frame.
        held: the pipeline held the last command (hand lost, or none seen yet): executed without the agent.
        gamma: the effective control ratio of the executed action (0 when held).
        gamma_requested: the ratio's γ at this frame (what the blend was asked for).
        a_h: (D,) the human action (retargeted from this frame).
        a_s: (D,) the action sent to the task.
        q_human: (nq,) the human-only retargeted joints (drawn white).
        keypoints: (21, 3) canonical-wrist-frame keypoints [m], or ``None``.
        obs: the task's observation after the step.
        success: the task's success after the step.
        clipped: action parts the task clipped.
        seconds: wall time per stage (``retarget``, ``blend``, ``sim``, ``view``, ``record``) [s].
        info: the pipeline's and blender's facts; ``event`` on a hold frame (``stalled``, ``out_of_order``).
        latency_s: [s] from the frame's capture to the command sent (``None``: the frame has no capture time).

    """

    frame: int
    timestamp: float
    detected: bool
    held: bool
    gamma: float
    gamma_requested: float
    a_h: np.ndarray
    a_s: np.ndarray
    q_human: np.ndarray
    keypoints: np.ndarray | None
    obs: np.ndarray
    success: bool
    clipped: tuple[str, ...]
    seconds: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    latency_s: float | None = None


@dataclass(frozen=True)
class TeleopResult:
    """What :meth:`TeleopSession.run` did.

    Attributes:
        frames: frames processed (= control steps = recorded frames).
        detected: frames with a hand.
        held_frames: frames executed as the held command (no hand).
        success: the task's success at the last frame.
        stopped_by: ``source`` (it ended), ``success``, ``max_frames``, ``command`` (``q`` / :meth:`stop`),
            ``horizon`` (the task's horizon), ``interrupt`` (Ctrl-C: the episode is unsuccessful, or dropped).
        episode: the committed dataset episode, or ``None`` without a recorder.
        wall_s: wall time of the loop [s].
        loop_hz: frames per second of wall time.
        stage_ms: mean milliseconds per frame of each stage (``source`` = waiting for the estimator).
        gamma_range: (min, max) effective γ over the episode.
        info: clipped-part counts, the source's description, ``events`` (hold frames by cause: ``stalled``,
            ``out_of_order``); with an asynchronous view ``view_frames_drawn``, ``view_frames_replaced`` (frames
            the viewer skipped because a newer one came before it could draw) and ``view_errors`` (updates the
            server did not take).

    """

    frames: int
    detected: int
    held_frames: int
    success: bool
    stopped_by: str
    episode: EpisodeInfo | None
    wall_s: float
    loop_hz: float
    stage_ms: dict[str, float]
    gamma_range: tuple[float, float]
    info: dict[str, Any] = field(default_factory=dict)


def physics_dt_for(control_hz: float, max_dt: float = 0.002) -> float:
    """The largest physics step <= ``max_dt`` [s] that divides the control period ``1 / control_hz`` evenly."""
    if not (math.isfinite(control_hz) and 0 < control_hz <= 1000):
        raise InvalidFieldError("control_hz", control_hz, "a rate in (0, 1000] Hz")
    period = 1.0 / control_hz
    return period / math.ceil(period / max_dt - 1e-9)


def make_teleop_task(name: str, control_hz: float, **options: Any) -> Task:
    """The simulated task ``name`` stepping at the camera's rate (one frame, one control step), no horizon.

    The physics step is :func:`physics_dt_for` (<= 2 ms, dividing the period); ``options`` are further
    :class:`~dexshare.sim.base.TaskConfig` fields.
    """
    from dexshare.sim import make

    options.setdefault("horizon", 10**9)
    return make(name, control_hz=float(control_hz), physics_dt=physics_dt_for(control_hz), **options)


def teleop_features(task: Task) -> dict[str, Any]:
    """The features of a teleoperation dataset for ``task``.

    dexshare's plus ``teleop.tracking_lost`` and ``teleop.clipped`` (1 on a frame whose hand was lost / whose
    action the task clipped, else 0).
    """
    from dexshare.datasets.lerobot_format import Feature, dexshare_features

    names = [f"{n}[{i}]" if s > 1 else n for n, s in task.spec.action_layout for i in range(s)]
    feats: dict[str, Any] = dexshare_features(task.obs_size, task.action_size, action_names=names)
    feats[TRACKING_LOST] = Feature((1,))
    feats[CLIPPED] = Feature((1,))
    return feats


class TeleopSession:
    """The live teleoperation loop (see the module docstring).

    Args:
        source: a :class:`~dexshare.hand.estimator.HandEstimator` (e.g. ``MediaPipeHandEstimator`` on a video or a
            camera) or any iterable of :class:`~dexshare.hand.estimator.HandFrame`.
        robot: the robot (a ``RobotModel`` or a registry name); must be the task's robot.
        task: the simulated task (built with :func:`make_teleop_task` for a camera's rate).
        blender: mixes a_h with the agent's action (``IdentityBlender`` for the human alone).
        ratio: the control-ratio policy (a :class:`~dexshare.teleop.LiveRatio` to change γ while running).
        agent: the agent behind ``blender`` (only recorded in the episode's ``extra``), or ``None``.
        view: a :class:`~dexshare.viz.HandView` to draw on (hand robots), or ``None`` (headless).
        recorder: a :class:`~dexshare.learn.DatasetWriter` with :func:`teleop_features`, or ``None``.
        config: :class:`TeleopConfig`.
        pipeline: your own :class:`~dexshare.retarget.pipeline.RetargetPipeline` (default: the robot's default
            retargeter with ``R_world_camera``, One-Euro filter, TrackingGuard).

    Raises:
        TeleopError: robot and task disagree, the blender's action size is not the task's, or a view is given for
            a robot that is not a hand.

    """

    def __init__(
        self,
        source: Iterable[HandFrame],
        robot: RobotModel | str,
        task: Task | str,
        blender: Blender,
        ratio: ControlRatio,
        agent: Any = None,
        view: HandView | None = None,
        recorder: DatasetWriter | None = None,
        *,
        config: TeleopConfig | None = None,
        pipeline: RetargetPipeline | None = None,
    ) -> None:
        from dexshare.robot import load_robot

        self.config = config or TeleopConfig()
        self.robot = robot if not isinstance(robot, str) else load_robot(robot)
        if isinstance(task, str):
            task = make_teleop_task(task, 30.0)
        self.task = task
        if task.spec.robot != self.robot.name:
            raise TeleopError(
                f"task {task.name!r} runs robot {task.spec.robot!r}, but the session was given {self.robot.name!r}; "
                f"valid: robot {task.spec.robot!r} for this task"
            )
        if blender.action_dim is not None and blender.action_dim != task.action_size:
            raise TeleopError(
                f"the blender's agent acts in {blender.action_dim} dimensions, task {task.name!r} in "
                f"{task.action_size}; valid: an agent trained on {task.name!r} (or the identity blender)"
            )
        if view is not None and self.robot.kind != "hand":
            raise TeleopError(
                f"the view draws hands; robot {self.robot.name!r} is a {self.robot.kind}; valid: a hand robot "
                "(allegro_right, allegro_left) or no view"
            )
        self.source = source
        self.blender = blender
        self.ratio = ratio
        self.agent = agent
        self.view = view
        self.recorder = recorder
        if pipeline is None:
            from dexshare.retarget import load_retargeter
            from dexshare.retarget.pipeline import RetargetPipeline

            rt = load_retargeter(
                self.robot,
                self.config.retarget_method,
                R_world_ref=self.config.R_world_camera,
                translation_scale=self.config.translation_scale,
            )
            pipeline = RetargetPipeline(rt)
        self.pipeline = pipeline
        self._stop = False
        self._obs: np.ndarray | None = None
        self._info: dict[str, Any] = {}
        self._T_human = np.eye(4)
        self._n = 0
        self._drawer: AsyncView | None = None
        self._objects: ObjectTracker

    # ------------------------------------------------------------------------------------------ control
    def stop(self) -> None:
        """Ask :meth:`run` to end the episode after the current frame (thread-safe)."""
        self._stop = True

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start an episode: reset the task, the pipeline, the blender and the ratio; return the first observation."""
        obs, info = self.task.reset(self.config.seed if seed is None else seed)
        self.pipeline.reset()
        self.blender.reset()
        self.ratio.reset()
        self._obs, self._info = obs, info
        self._T_human = np.array(info["T_world_wrist_cmd"], dtype=float)
        self._n = 0
        self._stop = False
        if self.view is not None:
            from dexshare.viz.objects import ObjectTracker

            self._objects = ObjectTracker(self.task)
        if self.view is not None and self.config.async_view and self._drawer is None:
            from dexshare.teleop.viewer import AsyncView

            self._drawer = AsyncView(self.view)
        return obs

    # ------------------------------------------------------------------------------------------ one frame
    def step(self, frame: HandFrame) -> TeleopStep:
        """Run one frame through the loop (retarget, blend, simulate, draw, record); :meth:`reset` first."""
        from dexshare.retarget.wrist import apply_delta

        if self._obs is None:
            raise TeleopError("step() before reset(): call session.reset() (or run()) first")
        obs = self._obs
        sec: dict[str, float] = {}
        t0 = time.perf_counter()
        st: PipelineStep = self.pipeline.step(frame)
        a_h = np.asarray(st.action, dtype=float)
        q_human = np.asarray(st.q, dtype=float)
        held = not st.detected
        if held and st.info.get("no_hand_yet"):
            fingers = np.asarray(self._info["fingers_cmd"], dtype=float)
            a_h = np.concatenate([np.zeros(6), fingers])
            if self.robot.kind == "hand":
                q_human = fingers.copy()
        t1 = time.perf_counter()
        sec["retarget"] = t1 - t0
        g_req = float(self.ratio.gamma)
        keys = ("tracking_lost", "lost_frames", "reacquiring", "event")
        info: dict[str, Any] = {k: st.info[k] for k in keys if k in st.info}
        if held:
            a_s, g_eff = a_h.copy(), 0.0
            if getattr(getattr(self.blender, "agent", None), "stateful", False):
                self.blender.blend(a_h, obs, 0.0)  # keeps the agent's state history consecutive; a_h unchanged
        else:
            res = self.blender.blend(a_h, obs, g_req)
            a_s = np.asarray(res.action, dtype=float)
            g_eff = float(np.asarray(res.gamma).reshape(-1)[0])
            info.update({k: v for k, v in res.info.items() if k in ("k", "K", "human_out_of_range", "agent_used")})
        t2 = time.perf_counter()
        sec["blend"] = t2 - t1
        captured = frame.info.get("captured_s")
        latency = None if captured is None else time.monotonic() - float(captured)
        obs_next, _reward, terminated, truncated, tinfo = self.task.step(a_s)
        if not held:
            self.ratio.update(a_h, a_s)
        t3 = time.perf_counter()
        sec["sim"] = t3 - t2
        self._T_human = apply_delta(self._T_human, a_h[:6])
        keypoints = None if st.keypoints is None else np.asarray(st.keypoints, dtype=float)
        if self.view is not None and self._n % self.config.view_every == 0:
            from dexshare.viz.view import ViewFrame

            q_shared = np.asarray(tinfo["fingers_cmd"], dtype=float)
            T_shared = np.asarray(tinfo["T_world_wrist"], dtype=float)
            objects = self._objects.now()
            vf = ViewFrame(q_human, q_shared, keypoints, self._T_human.copy(), T_shared, objects)
            if self._drawer is not None:
                self._drawer.submit(vf)
            else:
                self.view.update(vf.q_human, vf.q_shared, vf.keypoints, vf.T_world_wrist, vf.T_world_wrist_shared,
                                 vf.objects)  # fmt: skip
        t4 = time.perf_counter()
        sec["view"] = t4 - t3
        clipped = tuple(tinfo["clipped"])
        if self.recorder is not None:
            self.recorder.add_frame(
                {
                    "observation.state": obs,
                    "action": a_s,
                    "action.human": a_h,
                    "gamma": np.array([g_eff]),
                    "observation.hand_keypoints": keypoints,
                    TRACKING_LOST: np.array([1.0 if held else 0.0]),
                    CLIPPED: np.array([1.0 if clipped else 0.0]),
                }
            )
        sec["record"] = time.perf_counter() - t4
        info["terminated"], info["truncated"] = bool(terminated), bool(truncated)
        self._obs, self._info = obs_next, tinfo
        self._n += 1
        return TeleopStep(
            frame=int(frame.index),
            timestamp=float(frame.timestamp),
            detected=bool(st.detected),
            held=held,
            gamma=g_eff,
            gamma_requested=g_req,
            a_h=a_h,
            a_s=a_s,
            q_human=q_human,
            keypoints=keypoints,
            obs=obs_next,
            success=bool(tinfo["success"]),
            clipped=clipped,
            seconds=sec,
            info=info,
            latency_s=latency,
        )

    # ------------------------------------------------------------------------------------------ the loop
    def _frames(self) -> FrameFeed:
        frames = self.source.frames() if hasattr(self.source, "frames") else iter(self.source)
        hz, c = float(self.task.spec.control_hz), self.config
        return FrameFeed(iter(frames), hz, max(c.stall_after, 2.0 / hz), pipelined=c.pipelined)

    def run(self, on_step: Callable[[TeleopStep], None] | None = None, *, seed: int | None = None) -> TeleopResult:
        """Reset, then step through the source and commit the episode to the recorder.

        The loop ends with the source, or at success, ``max_frames``, :meth:`stop`, a ``q`` command or Ctrl-C
        (see the module docstring). ``on_step`` is called after every frame.
        """
        from dexshare.teleop.control import SoftInterrupt

        with SoftInterrupt() as interrupt:
            return self._run(on_step, seed, interrupt)

    def _run(
        self, on_step: Callable[[TeleopStep], None] | None, seed: int | None, interrupt: SoftInterrupt
    ) -> TeleopResult:
        self.reset(seed)
        dropped = 0
        totals = dict.fromkeys(STAGES, 0.0)
        detected = held = 0
        g_lo, g_hi = math.inf, -math.inf
        clipped: dict[str, int] = {}
        lost_frames: list[int] = []
        stopped_by = "source"
        success = False
        frames = self._frames()
        t_start = time.perf_counter()
        n = 0
        try:
            while True:
                if interrupt.requested:
                    stopped_by = "interrupt"
                    break
                if self._stop or bool(getattr(self.ratio, "stop_requested", False)):
                    stopped_by = "command"
                    break
                if self.config.max_frames is not None and n >= self.config.max_frames:
                    stopped_by = "max_frames"
                    break
                t0 = time.perf_counter()
                try:
                    frame = next(frames)
                except StopIteration:
                    break
                totals["source"] += time.perf_counter() - t0
                step = self.step(frame)
                n += 1
                for k, v in step.seconds.items():
                    totals[k] += v
                detected += step.detected
                if step.held:
                    held += 1
                    lost_frames.append(n - 1)
                g_lo, g_hi = min(g_lo, step.gamma), max(g_hi, step.gamma)
                for part in step.clipped:
                    clipped[part] = clipped.get(part, 0) + 1
                success = step.success
                if on_step is not None:
                    on_step(step)
                if success and self.config.end_on_success:
                    stopped_by = "success"
                    break
                if step.info["truncated"]:
                    stopped_by = "horizon"
                    break
        except KeyboardInterrupt:  # a second Ctrl-C (or no handler outside the main thread): mid-frame
            stopped_by = "interrupt"
            if self.recorder is not None:
                dropped = self.recorder.discard_episode()
        finally:
            frames.close()
        wall = time.perf_counter() - t_start
        view_info = self._close_drawer()
        extra = {
            "source": describe_source(self.source),
            "frames": n,
            "detected": detected,
            "held_frames": held,
            "held_frame_indices": index_ranges(lost_frames),
            "clipped": clipped,
            "stopped_by": stopped_by,
            "control_hz": float(self.task.spec.control_hz),
            "blender": type(self.blender).__name__,
            "agent": None if self.agent is None else type(self.agent).__name__,
            "gamma_commands": [r.command for r in getattr(self.ratio, "history", [])],
            "events": dict(frames.events),
            **view_info,
        }
        if stopped_by == "interrupt":
            extra["interrupted"] = True
            success = False  # the operator did not finish: an interrupted episode is not a demonstration
        episode = None
        if self.recorder is not None and n > 0 and not dropped:
            mode = "human" if g_hi <= 0.0 else "shared"
            episode = self.recorder.end_episode(
                task=self.task.spec.description, success=success, mode=mode, operator=self.config.operator,
                extra=extra,
            )  # fmt: skip
        return TeleopResult(
            frames=n,
            detected=detected,
            held_frames=held,
            success=success,
            stopped_by=stopped_by,
            episode=episode,
            wall_s=wall,
            loop_hz=n / wall if wall > 0 else 0.0,
            stage_ms={k: 1000.0 * v / max(n, 1) for k, v in totals.items()},
            gamma_range=(g_lo, g_hi) if n else (0.0, 0.0),
            info={"clipped": clipped, "source": extra["source"], "events": dict(frames.events), **view_info}
            | ({"dropped_frames": dropped} if dropped else {}),
        )

    def _close_drawer(self) -> dict[str, int]:
        """Stop the view thread (drawing its last frame); how many frames it drew and how many were replaced."""
        drawer, self._drawer = self._drawer, None
        if drawer is None:
            return {}
        drawer.close()
        return {
            "view_frames_drawn": drawer.drawn,
            "view_frames_replaced": drawer.replaced,
            "view_errors": drawer.errors,
        }

    def close(self) -> None:
        """Release the source (estimator), the view thread and the view."""
        self._close_drawer()
        close = getattr(self.source, "close", None)
        if close is not None:
            close()
        if self.view is not None:
            self.view.close()

    def __enter__(self) -> TeleopSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
