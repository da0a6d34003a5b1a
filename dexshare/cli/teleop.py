"""``dexshare teleop``: the live loop from a video or a camera, recorded to a dataset; ``dexshare bench teleop``."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import click

from dexshare.cli._util import dexshare_errors, one_core, print_json
from dexshare.extras import require

DEFAULT_VIDEO = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "human_hand_video.mp4"
WARMUP_FRAMES = 10  # excluded from the benchmark's steady-state rate (first-call imports and solver set-up)


def _source_fps(source: str) -> float:
    """The frame rate of a video file [Hz] (30 for a camera index or a video that does not say)."""
    from dexshare.hand.sources import classify_source

    kind, location = classify_source(source)
    if kind != "video":
        return 30.0
    cv2 = require("cv2", extra="vision")

    cap = cv2.VideoCapture(str(location))
    try:
        fps = float(cap.get(cv2.CAP_PROP_FPS))
    finally:
        cap.release()
    return fps if math.isfinite(fps) and fps > 0 else 30.0


class _Primed:
    """An estimator whose first frame was already read; iterates that frame, then the rest.

    A source that cannot be opened (no such camera, an unreadable video) fails before the dataset folder exists.
    Like the estimator's own stream it has ``next_frame(timeout)`` where that stream has it (produced in the
    background: the loop adds no thread for it).
    """

    def __init__(self, estimator: Any) -> None:
        self.estimator = estimator
        self.source = estimator.source
        self._frames = estimator.frames()
        self._first: Any = next(self._frames)
        if callable(getattr(self._frames, "next_frame", None)):
            self.next_frame = self._next_frame

    def __iter__(self) -> _Primed:
        return self

    def __next__(self) -> Any:
        first, self._first = self._first, None
        return first if first is not None else next(self._frames)

    def _next_frame(self, timeout: float | None) -> Any:
        first, self._first = self._first, None
        return first if first is not None else self._frames.next_frame(timeout)

    def close(self) -> None:
        """Stop the estimator's threads and release it."""
        close = getattr(self._frames, "close", None)
        if close is not None:
            close()
        self.estimator.close()


def build_blender(agent_dir: Path | None, gamma: str, task: Any) -> tuple[Any, Any, Any]:
    """(agent or None, blender, LiveRatio) for ``--agent`` / ``--gamma`` (refuses γ > 0 or auto without an agent)."""
    from dexshare.blend import AdaptiveRatio, IdentityBlender
    from dexshare.errors import TeleopError
    from dexshare.teleop.control import LiveRatio

    if agent_dir is None:
        return None, IdentityBlender(task.action_size), LiveRatio(gamma, agent_available=False)
    from dexshare.agents import DiffusionAgent, load_agent
    from dexshare.blend import DiffusionBlender, LinearBlender

    agent = load_agent(agent_dir)
    if agent.state_dim != task.obs_size or agent.action_dim != task.action_size:
        raise TeleopError(
            f"agent {agent_dir} maps states ({agent.state_dim},) to actions ({agent.action_dim},); task "
            f"{task.name!r} has states ({task.obs_size},) and actions ({task.action_size},); valid: an agent "
            f"trained on {task.name!r}"
        )
    blender = DiffusionBlender(agent) if isinstance(agent, DiffusionAgent) else LinearBlender(agent)
    scale = None
    if agent.action_norm is not None:
        import numpy as np

        scale = np.maximum(np.asarray(agent.action_norm.scale, dtype=float).reshape(-1), 1e-6)
    adaptive = AdaptiveRatio(0.5, smoothing=0.5, scale=scale)
    return agent, blender, LiveRatio(gamma, adaptive=adaptive, agent_available=True)


@click.command("teleop")
@click.option("--source", required=True, help="A video file, a camera index (0, 1, ...) or a folder of images.")
@click.option("--robot", "robot_name", default="allegro_right", show_default=True, help="Robot (the task's robot).")
@click.option("--task", "task_name", default="hand_pick_place", show_default=True, help="Simulated task.")
@click.option(
    "--gamma",
    default="0",
    show_default=True,
    help="The agent's share: a number in [0, 1] or 'auto' (adaptive). Above 0 needs --agent.",
)
@click.option(
    "--agent",
    "agent_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="Agent checkpoint folder (Agent.save): a DiffusionAgent is blended by diffusion, others linearly.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/teleop"),
    show_default=True,
    help="Dataset folder to record the episode to (appended to if it exists).",
)
@click.option("--no-viewer", is_flag=True, help="Headless: no meshcat server.")
@click.option("--model", "model_path", default=None, help="hand_landmarker.task (default: the usual lookup).")
@click.option("--mirrored", is_flag=True, help="The frames are mirror images (a selfie-view camera stream).")
@click.option("--max-frames", type=int, default=None, help="Stop after this many frames.")
@click.option("--seed", default=0, show_default=True, help="The task's reset seed.")
@click.option("--no-stdin", is_flag=True, help="Do not read gamma commands from stdin.")
@click.option("--status-every", default=30, show_default=True, help="A status line on stderr every N frames (0: off).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def teleop(
    source: str,
    robot_name: str,
    task_name: str,
    gamma: str,
    agent_dir: Path | None,
    out: Path,
    no_viewer: bool,
    model_path: str | None,
    mirrored: bool,
    max_frames: int | None,
    seed: int,
    no_stdin: bool,
    status_every: int,
    as_json: bool,
) -> None:
    """Teleoperate a simulated task from a camera or a video, with an agent sharing control, recording a dataset.

    Frames -> MediaPipe hand keypoints -> retargeting (One-Euro filter, hand-lost guard) -> blending -> MuJoCo
    -> meshcat (127.0.0.1) -> the dataset in --out (one episode, one frame per camera frame; the task steps at
    the source's frame rate). Without --agent γ must be 0: there is nothing to share control with.

    Change γ while it runs by typing on stdin, one command per line: a number in [0, 1], '+' / '-' (0.1
    steps), 'auto' (adaptive), 'h' (γ = 0, the human alone), 'q' (stop and record the episode).
    Ctrl-C also stops and records the episode, as unsuccessful; a second Ctrl-C drops it (and says so).
    """
    from dexshare.datasets import DatasetWriter
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.robot import load_robot
    from dexshare.teleop.control import StdinCommands
    from dexshare.teleop.session import TeleopConfig, TeleopSession, make_teleop_task, teleop_features

    robot = load_robot(robot_name)
    fps = round(_source_fps(source))
    task = make_teleop_task(task_name, fps)
    agent, blender, ratio = build_blender(agent_dir, gamma, task)
    estimator = MediaPipeHandEstimator(source, model_path=model_path, mirrored_input=mirrored)
    try:
        primed = _Primed(estimator)  # opens the camera / decodes frame 0 now: nothing is written if that fails
    except BaseException:
        estimator.close()
        raise
    view = None
    if not no_viewer:
        from dexshare.viz.view import HandView

        view = HandView(robot, live=True)
        click.echo(f"[teleop] meshcat viewer (127.0.0.1 only): {view.web_url}", err=True)
    writer = DatasetWriter(out, fps=fps, features=teleop_features(task), robot_type=robot.name)
    config = TeleopConfig(seed=seed, max_frames=max_frames, operator="teleop")
    if not no_stdin:
        StdinCommands(ratio).start()

    def status(step: Any) -> None:
        if status_every and (step.frame + 1) % status_every == 0:
            hand = "yes" if step.detected else "lost"
            sys.stderr.write(
                f"[teleop] frame {step.frame + 1} hand={hand} gamma={step.gamma:.3f} ({ratio.mode}) "
                f"clipped={','.join(step.clipped) or '-'}\n"
            )
            sys.stderr.flush()

    try:
        with writer:
            session = TeleopSession(primed, robot, task, blender, ratio, agent, view, writer, config=config)
            result = session.run(status)
    finally:
        primed.close()
        if view is not None:
            view.close()
    row = {
        "source": str(source),
        "robot": robot.name,
        "task": task.name,
        "control_hz": fps,
        "frames": result.frames,
        "detected": result.detected,
        "held_frames": result.held_frames,
        "success": result.success,
        "stopped_by": result.stopped_by,
        "dataset": str(out),
        "episode": None if result.episode is None else result.episode.index,
        "gamma_min": round(result.gamma_range[0], 4),
        "gamma_max": round(result.gamma_range[1], 4),
        "gamma_commands": [r.command for r in ratio.history],
        "loop_hz": round(result.loop_hz, 2),
        "stage_ms": {k: round(v, 3) for k, v in result.stage_ms.items()},
        "clipped": result.info["clipped"],
        "viewer": view is not None,
        **{k: v for k, v in result.info.items() if k.startswith("view_")},
    }
    if result.stopped_by == "interrupt":
        dropped = result.info.get("dropped_frames", 0)
        row["dropped_frames"] = dropped
        click.echo(
            f"[teleop] interrupted (Ctrl-C): the episode's {dropped} frames were dropped; {out} holds only "
            "the episodes committed before"
            if dropped or result.episode is None
            else f"[teleop] interrupted (Ctrl-C): episode {result.episode.index} committed as unsuccessful",
            err=True,
        )
    if as_json:
        print_json(row)
    elif result.episode is not None:
        click.echo(
            f"recorded episode {row['episode']} to {out}: {result.frames} frames ({result.detected} with a hand, "
            f"{result.held_frames} held), success={result.success}, stopped by {result.stopped_by}, "
            f"{row['loop_hz']} frames/s"
        )


def _steady(values: list[float]) -> list[float]:
    """The values after the warm-up frames (all of them for a short run)."""
    return values[WARMUP_FRAMES:] if len(values) > 2 * WARMUP_FRAMES else values


def _timed_run(video: Path, model: str | None, frames: int, viewer: bool) -> dict[str, Any]:
    import time

    import numpy as np

    from dexshare.blend import IdentityBlender
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.robot import load_robot
    from dexshare.teleop.control import LiveRatio
    from dexshare.teleop.session import TeleopConfig, TeleopSession, make_teleop_task

    robot = load_robot("allegro_right")
    task = make_teleop_task("hand_pick_place", round(_source_fps(str(video))))
    est = MediaPipeHandEstimator(video, model_path=model)
    view = client = None
    if viewer:
        from dexshare.viz.live import WebsocketCounter
        from dexshare.viz.view import HandView

        view = HandView(robot, live=True)
        client = WebsocketCounter(str(view.web_url))  # a browser tab stand-in: the server forwards every command
    stamps: list[float] = []
    latency: list[float] = []
    stages: dict[str, list[float]] = {}

    def on_step(step: Any) -> None:
        stamps.append(time.perf_counter())
        latency.append(np.nan if step.latency_s is None else step.latency_s)
        for k, v in step.seconds.items():
            stages.setdefault(k, []).append(v)

    config = TeleopConfig(max_frames=frames, end_on_success=False)
    session = TeleopSession(est, robot, task, IdentityBlender(task.action_size), LiveRatio(0.0), view=view,
                            config=config)  # fmt: skip
    server_stats: dict[str, int] = {}
    try:
        t0 = time.perf_counter()
        result = session.run(on_step)
        if view is not None:
            server_stats = view.sink.server_stats()  # type: ignore[attr-defined]
    finally:
        est.close()
        if client is not None:
            client.close()
        if view is not None:
            view.close()
    step_s = np.asarray(_steady(list(np.diff([t0, *stamps]))), dtype=float)
    lat = np.asarray(_steady(latency), dtype=float)
    lat = lat[np.isfinite(lat)]
    skip = len(stamps) - len(step_s)
    ms = {k: round(1000.0 * sum(v[skip:]) / max(len(v) - skip, 1), 3) for k, v in stages.items()}
    row: dict[str, Any] = {
        "frames": result.frames,
        "fps": round(float(len(step_s) / step_s.sum()), 2),
        "ms_median": round(float(np.median(step_s) * 1000.0), 2),
        "ms_p95": round(float(np.percentile(step_s, 95) * 1000.0), 2),
        "latency_ms_median": round(float(np.median(lat) * 1000.0), 2) if lat.size else None,
        "latency_ms_p95": round(float(np.percentile(lat, 95) * 1000.0), 2) if lat.size else None,
        "stage_ms": ms,
        "mediapipe_ms": round(1000.0 * est.detect_seconds / max(result.frames, 1), 3),
        "events": result.info["events"],
    }
    if viewer:
        drawn = int(result.info.get("view_frames_drawn", 0))
        row.update(
            view_frames_drawn=drawn,
            view_frames_replaced=int(result.info.get("view_frames_replaced", 0)),
            view_errors=int(result.info.get("view_errors", 0)),
            view_hz=round(drawn / result.wall_s, 2) if result.wall_s > 0 else 0.0,
            view_batches_dropped_for_slow_tabs=int(server_stats.get("dropped", 0)),
        )
    return row


def video_option(help_text: str) -> Any:
    """The ``--video`` option of the video benchmarks: the shared recording by default, where it is beside us."""
    return click.option(
        "--video",
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        default=DEFAULT_VIDEO if DEFAULT_VIDEO.is_file() else None,
        required=not DEFAULT_VIDEO.is_file(),
        show_default=True,
        help=help_text,
    )


def _ratios(mp_ms: float, viewer: dict[str, Any]) -> dict[str, Any]:
    """The goals' ratios of one viewer run, against MediaPipe's own time per frame ``mp_ms`` [ms]."""
    lat = viewer["latency_ms_median"]
    return {
        "rate_viewer_over_mediapipe": round(viewer["fps"] * mp_ms / 1000.0, 3),
        "p95_over_median_viewer": round(viewer["ms_p95"] / viewer["ms_median"], 3),
        "latency_median_over_mediapipe": None if lat is None else round(lat / mp_ms, 3),
        "view_hz_over_target": round(viewer["view_hz"] / min(20.0, viewer["fps"]), 3),
    }


@click.command("teleop")
@video_option("The video to run the loop on (a camera stand-in).")
@click.option("--model", "model_path", default=None, help="hand_landmarker.task (default: the usual lookup).")
@click.option("--frames", default=300, show_default=True, help="Frames per run.")
@click.option("--repeats", default=1, show_default=True, help="Alternate the three passes; the best of each.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_teleop(video: Path, model_path: str | None, frames: int, repeats: int, as_json: bool) -> None:
    """The teleop loop's rate and latency on a video, one core for BLAS, without and with the viewer.

    Each repeat runs MediaPipe alone on the same frames (decoded beforehand, as ``bench video``), then the loop
    headless, then with a 127.0.0.1 meshcat server and a websocket client attached; steady state (after the first
    frames). Per run: the rate and the median and p95 step, the glass-to-command latency (from the frame reaching
    the estimator to the command sent to the task: median, p95), the held steps by cause (``events``); with the
    viewer, the view's rate, the frames it replaced, the updates the server did not take and the batches dropped
    for a slow tab. The ratios compare a viewer run with MediaPipe's own time per frame: the best of each
    (top level), and each repeat's viewer run with the MediaPipe pass just before it (``ratios_per_repeat``:
    other processes on the machine slow any pass at random).
    """
    from dexshare.cli.bench_video import raw_pass

    one_core()
    best_mp = math.inf
    best: dict[str, dict[str, Any]] = {}
    per_repeat = []
    for _ in range(max(1, repeats)):
        n_raw, raw_s, _ = raw_pass(str(video), model_path, frames)
        mp_ms = 1000.0 * raw_s / max(n_raw, 1)
        best_mp = min(best_mp, mp_ms)
        runs = {"no_viewer": _timed_run(video, model_path, frames, viewer=False),
                "viewer": _timed_run(video, model_path, frames, viewer=True)}  # fmt: skip
        for key, run in runs.items():
            if key not in best or run["fps"] > best[key]["fps"]:
                best[key] = run
        per_repeat.append({"mediapipe_raw_ms": round(mp_ms, 3), **_ratios(mp_ms, runs["viewer"])})
    headless, viewer = best["no_viewer"], best["viewer"]
    row = {"video": str(video), "robot": "allegro_right", "task": "hand_pick_place", "warmup_frames": WARMUP_FRAMES,
           "repeats": max(1, repeats), "mediapipe_raw_ms": round(best_mp, 3),
           "fps_mediapipe_raw": round(1000.0 / best_mp, 2), "fps_no_viewer": headless["fps"],
           "fps_viewer": viewer["fps"], **_ratios(best_mp, viewer), "ratios_per_repeat": per_repeat,
           "no_viewer": headless, "viewer": viewer}  # fmt: skip
    if as_json:
        print_json(row)
    else:
        click.echo(
            f"teleop loop: {row['fps_no_viewer']} frames/s headless, {row['fps_viewer']} with the viewer "
            f"(MediaPipe alone {row['fps_mediapipe_raw']}); latency median {viewer['latency_ms_median']} ms"
        )
