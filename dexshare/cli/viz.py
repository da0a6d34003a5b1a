"""``dexshare viz ...``: meshcat views of the human-only (white) and shared-control (cyan) hands; ``bench viz``."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from dexshare.cli._util import dexshare_errors, one_core, print_json

LIVE_TARGET_HZ = 30.0


@click.group()
def viz() -> None:
    """Meshcat views: human-only (white) vs shared-control (cyan) hands, static HTML pages, live playback."""


@viz.command("demo")
@click.option(
    "--html",
    "html_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the episode to this self-contained HTML page (timeline in its Animations panel).",
)
@click.option("--live", is_flag=True, help="Play it on a meshcat server on 127.0.0.1 (prints the address).")
@click.option("--robot", "robot_name", default="allegro_right", show_default=True, help="Robot to draw.")
@click.option("--frames", default=60, show_default=True, help="Frames of the episode.")
@click.option("--gamma", default=0.5, show_default=True, help="Control ratio (the agent's share) of the shared hand.")
@click.option("--task", "task_name", default="hand_pick_place", show_default=True, help="Task of the real episode.")
@click.option("--train-steps", default=400, show_default=True, help="Optimisation steps of the on-the-spot agent.")
@click.option("--seed", default=0, show_default=True, help="Seed of the agent and the episode.")
@click.option("--synthetic", is_flag=True, help="The built-in synthetic reach-and-grasp instead (no simulation).")
@click.option("--loops", default=1, show_default=True, help="With --live: times to play it (0: until Ctrl-C).")
@click.option(
    "--screenshot",
    "png",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="With --html: also render the page in headless Chromium to this PNG and count hand pixels.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def demo(
    html_path: Path | None,
    live: bool,
    robot_name: str,
    frames: int,
    gamma: float,
    task_name: str,
    train_steps: int,
    seed: int,
    synthetic: bool,
    loops: int,
    png: Path | None,
    as_json: bool,
) -> None:
    """Record a short real shared-control episode of the default task and draw it as a page or live.

    A SimulatedHuman is the human (white: its action); a diffusion agent trained on the spot on
    three expert demonstrations shares control at --gamma through the diffusion blender (cyan: the
    executed action, in MuJoCo, with the task's objects). The page's caption says how the agent was
    trained and whether the episode succeeded. --synthetic draws the built-in synthetic reach-and-grasp
    instead (no simulation, no agent; the page says it is synthetic).
    """
    from dexshare.robot import load_robot
    from dexshare.viz.demo import shared_control_episode, synthetic_grasp_episode
    from dexshare.viz.view import HandView

    if html_path is None and not live:
        raise click.UsageError("give --html FILE (a static page) or --live (a meshcat server on 127.0.0.1)")
    if png is not None and html_path is None:
        raise click.UsageError("--screenshot needs --html")
    robot = load_robot(robot_name)
    episode: Any
    if synthetic:
        episode = synthetic_grasp_episode(robot, frames, gamma)
        extra: dict[str, object] = {}
    else:
        from dexshare.sim import make

        task_robot = make(task_name).spec.robot
        if task_robot != robot.name:
            raise click.UsageError(
                f"task {task_name!r} runs robot {task_robot!r}; valid: --robot {task_robot} (or --synthetic)"
            )
        episode = shared_control_episode(task_name, frames, gamma, seed=seed, train_steps=train_steps)
        extra = dict(episode.info)
    out: dict[str, object] = {"robot": robot.name, "frames": len(episode.frames), "gamma": gamma,
                              "synthetic": synthetic, "description": episode.description, **extra}  # fmt: skip
    from dexshare.viz.config import ViewConfig

    config, frames_to_draw = ViewConfig(), list(episode.frames)
    if not synthetic:  # a task episode moves across the scene: frame it around the hands' mean position
        from dexshare.viz.demo import episode_framing, recentre

        spacing, centre, distance = episode_framing(robot, episode.frames)
        config = ViewConfig(spacing=spacing, camera_distance=distance)
        frames_to_draw = recentre(episode.frames, centre)
    if html_path is not None:
        view = HandView(robot, config)
        recording = view.record(frames_to_draw)
        if not synthetic:
            view.set_camera(target=np.zeros(3))
        page = view.to_html(html_path, caption=episode.description)
        view.close()
        out.update(html=str(page), html_bytes=page.stat().st_size, duration_s=round(recording.duration_s, 3))
        if png is not None:
            from dexshare.viz.browser import count_hand_pixels, screenshot

            shot = screenshot(page, png)
            out.update(screenshot=str(shot), pixels=dataclasses.asdict(count_hand_pixels(shot)))
        if not as_json:
            click.echo(f"wrote {page} ({out['html_bytes']} bytes): {episode.description}")
    if live:
        from dexshare.viz.live import play

        with HandView(robot, config, live=True) as view:
            click.echo(f"meshcat viewer (127.0.0.1 only): {view.web_url}", err=as_json)
            if not synthetic:
                view.set_camera(target=np.zeros(3))
            rates = []
            n = 0
            try:
                while loops == 0 or n < loops:
                    rates.append(play(view, frames_to_draw))
                    n += 1
                    time.sleep(0.5)
            except KeyboardInterrupt:
                pass
            out.update(web_url=view.web_url, loops=n, achieved_hz=round(min(rates), 2) if rates else None)
    if as_json:
        print_json(out)


@viz.command("episode")
@click.argument("dataset", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--episode", "index", type=int, required=True, help="Episode index in the dataset.")
@click.option(
    "--html",
    "html_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Page to write (default: episode_<N>.html in the current folder).",
)
@click.option("--robot", "robot_name", default=None, help="Robot to draw (default: the dataset's robot_type).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line of results.")
@dexshare_errors
def episode(dataset: Path, index: int, html_path: Path | None, robot_name: str | None, as_json: bool) -> None:
    """Render one episode of a dexshare dataset: action.human on the white hand, action on the cyan one.

    Wrist poses are the actions' dp, dr integrated from the identity; the dataset stores neither the
    start pose nor the task's objects, so those are not drawn.
    """
    from dexshare.datasets import DexshareDataset
    from dexshare.robot import load_robot
    from dexshare.viz.dataset_view import load_episode
    from dexshare.viz.episode import render_episode

    robot_name = robot_name or DexshareDataset(dataset).robot_type
    if not robot_name:
        raise click.UsageError("the dataset names no robot_type: pass --robot NAME (see `dexshare robots`)")
    robot = load_robot(robot_name)
    arrays = load_episode(dataset, index, robot)
    out_path = html_path or Path(f"episode_{index}.html")
    caption = (
        f"{dataset.name} episode {index} ({arrays.info['task']}, mode {arrays.info['mode']}): white = action.human, "
        "cyan = executed action; wrists integrated from the identity, objects not stored"
    )
    result = render_episode(
        robot,
        arrays.q_human,
        arrays.q_shared,
        arrays.keypoints,
        T_world_wrist=arrays.T_world_wrist,
        T_world_wrist_shared=arrays.T_world_wrist_shared,
        fps=arrays.fps,
        html=out_path,
        caption=caption,
    )
    row = {"dataset": str(dataset), "episode": index, "robot": robot.name, "html": str(result.path),
           "html_bytes": result.html_bytes, "frames": result.recording.n_frames, "fps": result.recording.fps,
           **{k: v for k, v in result.recording.info.items() if v}, "info": arrays.info}  # fmt: skip
    if as_json:
        print_json(row)
    else:
        click.echo(f"wrote {result.path} ({result.html_bytes} bytes, {result.recording.n_frames} frames)")


@click.command("viz")
@click.option("--robot", "robot_name", default="allegro_right", show_default=True, help="Robot to draw.")
@click.option("--updates", default=300, show_default=True, help="Updates to time.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON line.")
@dexshare_errors
def bench_viz(robot_name: str, updates: int, as_json: bool) -> None:
    """Live view: HandView.update rate against a local meshcat server with a websocket client attached."""
    from dexshare.robot import load_robot
    from dexshare.viz.live import measure_update_rate

    one_core()
    result = measure_update_rate(load_robot(robot_name), updates)
    row = {"robot": robot_name, **dataclasses.asdict(result), "target_hz": LIVE_TARGET_HZ,
           "meets_target": result.updates_per_s >= LIVE_TARGET_HZ}  # fmt: skip
    for key in ("updates_per_s", "ms_per_update", "ms_p95", "commands_per_update"):
        row[key] = round(float(row[key]), 3)
    if as_json:
        print_json(row)
    else:
        click.echo(
            f"{robot_name}: {row['updates_per_s']} updates/s ({row['ms_per_update']} ms mean, {row['ms_p95']} ms p95, "
            f"{row['commands_per_update']} commands each); client got {row['client_messages']}/"
            f"{row['client_expected']} messages"
        )
