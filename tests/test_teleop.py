"""The live teleoperation loop: γ commands, hand-lost holds, recording, the CLI over the real shared video."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dexshare.blend import DiffusionBlender, IdentityBlender
from dexshare.cli import main
from dexshare.datasets import DatasetWriter, DexshareDataset
from dexshare.errors import AgentRequiredError, GammaCommandError, InvalidGammaError, TeleopError, ViewerServerError
from dexshare.hand.estimator import HandFrame
from dexshare.learn.quick_agent import train_quick_agent
from dexshare.retarget.pipeline import keypoint_frames
from dexshare.sim.base import TaskConfig
from dexshare.teleop import (
    LiveRatio,
    StdinCommands,
    TeleopConfig,
    TeleopSession,
    make_teleop_task,
    physics_dt_for,
    teleop_features,
)
from dexshare.teleop.session import CLIPPED, TRACKING_LOST
from dexshare.viz import task_objects

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------- γ commands
def test_live_ratio_commands_change_gamma_and_never_clip():
    r = LiveRatio(0.0, agent_available=True)
    assert r.gamma == 0.0 and r.mode == "manual"
    assert r.command("0.4").gamma == pytest.approx(0.4)
    assert r.command(" + ").gamma == pytest.approx(0.5)
    assert r.command("-").gamma == pytest.approx(0.4)
    r.command("1")
    with pytest.raises(GammaCommandError, match="leaves"):
        r.command("+")  # 1.1 is refused, not clipped to 1
    assert r.gamma == 1.0
    with pytest.raises(InvalidGammaError):
        r.command("1.5")
    with pytest.raises(GammaCommandError, match=r"valid commands: .*auto"):
        r.command("faster")
    assert r.command("auto").mode == "auto" and r.gamma == pytest.approx(0.5)  # the adaptive policy's initial γ
    assert r.command("h").gamma == 0.0 and r.mode == "manual"
    assert not r.stop_requested and r.command("q").stop and r.stop_requested
    assert [c.command for c in r.history] == ["0.4", "+", "-", "1", "auto", "h", "q"]


def test_without_an_agent_only_the_human_alone():
    with pytest.raises(AgentRequiredError, match="--agent"):
        LiveRatio(0.3)
    with pytest.raises(AgentRequiredError):
        LiveRatio("auto")
    r = LiveRatio(0.0)
    for cmd in ("0.2", "+", "auto"):
        with pytest.raises(AgentRequiredError):
            r.command(cmd)
    assert r.gamma == 0.0 and r.command("0").gamma == 0.0


def test_stdin_commands_thread_applies_and_reports_refusals():
    r = LiveRatio(0.0, agent_available=True)
    lines: list[str] = []
    reader = StdinCommands(r, io.StringIO("0.3\n\nbogus\n+\nq\n0.9\n"), report=lines.append).start()
    reader._thread.join(5.0)
    assert r.gamma == pytest.approx(0.4)  # 0.9 came after q: not read
    assert [a.command for a in reader.applied] == ["0.3", "+", "q"]
    assert reader.refused[0][0] == "bogus" and any(line.startswith("refused") for line in lines)
    assert r.stop_requested


# ---------------------------------------------------------------------------------------------- task helpers
@pytest.mark.parametrize("hz", [20.0, 30.0, 25.0, 60.0, 29.0])
def test_physics_step_divides_the_camera_period(hz):
    dt = physics_dt_for(hz)
    assert dt <= 0.002 + 1e-12
    TaskConfig(control_hz=hz, physics_dt=dt)  # the task's own check accepts it


def test_task_objects_are_drawn_at_their_simulated_poses():
    task = make_teleop_task("hand_pick_place", 30)
    task.reset(3)
    objs = task_objects(task)
    names = {o.name for o in objs.objects}
    assert "block" in names and sum(n.startswith("container") for n in names) == 5 and not objs.skipped
    block = next(o for o in objs.objects if o.name == "block")
    p, R = task.body_pose("block")
    np.testing.assert_allclose(block.T_world_object[:3, 3], p, atol=1e-9)
    np.testing.assert_allclose(block.T_world_object[:3, :3], R, atol=1e-9)
    assert block.size == pytest.approx((0.06, 0.1, 0.07))
    floor = next(o for o in objs.objects if o.name == "container_floor")
    r, g, b = (floor.color >> 16) & 255, (floor.color >> 8) & 255, floor.color & 255
    assert max(r, g, b) < 170  # a light-grey fixture is darkened: it must not read as the white hand
    raw = next(o for o in task_objects(task, avoid_hand_colors=False).objects if o.name == "container_floor")
    assert raw.color == (191 << 16) | (191 << 8) | 199  # fixture_mat rgba 0.75 0.75 0.78 as given


# ---------------------------------------------------------------------------------------------- the session
@pytest.fixture(scope="module")
def quick_agent():
    """A real DiffusionAgent trained briefly on scripted-expert demonstrations at the camera's 30 Hz."""
    task = make_teleop_task("hand_pick_place", 30, horizon=300)
    return train_quick_agent(task, episodes=2, steps=150, seed=0)


def _frames_with_gaps(keypoints_file, n=40, lost=range(10, 16)):
    kp = np.load(keypoints_file, mmap_mode="r")[:n]
    for f in keypoint_frames(kp, fps=30.0):
        yield HandFrame(f.index, f.timestamp, None, {"source": "test gap"}) if f.index in lost else f


def test_session_holds_on_lost_frames_and_records_them(human_keypoints_file, tmp_path, quick_agent):
    task = make_teleop_task("hand_pick_place", 30)
    blender = DiffusionBlender(quick_agent.agent)
    ratio = LiveRatio(0.5, agent_available=True)
    with DatasetWriter(tmp_path / "ds", fps=30, features=teleop_features(task), robot_type="allegro_right") as w:
        session = TeleopSession(
            _frames_with_gaps(human_keypoints_file), "allegro_right", task, blender, ratio, quick_agent.agent,
            recorder=w, config=TeleopConfig(end_on_success=False),
        )  # fmt: skip
        steps = []
        result = session.run(steps.append)
    assert result.frames == 40 and result.held_frames == 6 and result.detected == 34
    held = [s for s in steps if s.held]
    assert [s.frame for s in held] == list(range(10, 16))
    for s in held:  # the held command: zero wrist delta, the last fingers, no agent
        np.testing.assert_array_equal(s.a_h[:6], 0.0)
        np.testing.assert_array_equal(s.a_s, s.a_h)
        np.testing.assert_allclose(s.a_h[6:], steps[9].a_h[6:])
        assert s.gamma == 0.0 and s.keypoints is None
    live = [s for s in steps if not s.held]
    assert all(s.gamma == pytest.approx(0.5) for s in live)
    assert any(np.abs(s.a_s - s.a_h).max() > 1e-3 for s in live)  # the agent really changed the action
    ds = DexshareDataset(tmp_path / "ds")
    ep = ds.episode(0)
    assert ds.episodes[0].mode == "shared" and ds.episodes[0].extra["held_frame_indices"] == [[10, 15]]
    lost = np.asarray(ep[TRACKING_LOST]).reshape(-1)
    np.testing.assert_array_equal(np.flatnonzero(lost), np.arange(10, 16))
    kp = np.asarray(ep["observation.hand_keypoints"])
    assert np.all(np.isnan(kp[10:16])) and np.all(np.isfinite(kp[:10])) and np.all(np.isfinite(kp[16:]))
    g = np.asarray(ep["gamma"]).reshape(-1)
    np.testing.assert_allclose(g[10:16], 0.0)
    np.testing.assert_allclose(g[:10], 0.5)
    np.testing.assert_allclose(np.asarray(ep["action"]), np.stack([s.a_s for s in steps]), atol=1e-6)
    assert set(np.asarray(ep[CLIPPED]).reshape(-1)) <= {0.0, 1.0}


def test_before_the_first_hand_the_task_keeps_its_own_command(tmp_path):
    task = make_teleop_task("hand_pick_place", 30)
    frames = [HandFrame(i, i / 30, None, {}) for i in range(3)]
    session = TeleopSession(frames, "allegro_right", task, IdentityBlender(22), LiveRatio(0.0))
    obs0 = session.reset()
    fingers0 = obs0[7:23].astype(float)
    steps = [session.step(f) for f in frames]
    for s in steps:
        assert s.held and np.all(s.a_h[:6] == 0.0)
        np.testing.assert_allclose(s.a_h[6:], fingers0, atol=0.05)  # the reset finger command, not neutral


def test_session_rejects_mismatched_parts(quick_agent):
    task = make_teleop_task("hand_pick_place", 30)
    with pytest.raises(TeleopError, match="allegro_right"):
        TeleopSession([], "panda_gripper", task, IdentityBlender(), LiveRatio(0.0))
    with pytest.raises(TeleopError, match="22"):
        TeleopSession([], "allegro_right", task, IdentityBlender(7), LiveRatio(0.0))
    with pytest.raises(TeleopError, match="reset"):
        TeleopSession([], "allegro_right", task, IdentityBlender(), LiveRatio(0.0)).step(HandFrame(0, 0.0, None))


# ---------------------------------------------------------------------------------------------- the command
def test_cli_refuses_gamma_without_an_agent():
    result = CliRunner().invoke(main, ["teleop", "--source", "0", "--gamma", "0.4", "--no-viewer"])
    assert result.exit_code != 0 and "AgentRequiredError" in result.output and "--agent" in result.output


def test_cli_teleop_over_the_whole_shared_video(hand_video_file, hand_model_file, tmp_path):
    out = tmp_path / "teleop"
    args = ["teleop", "--source", str(hand_video_file), "--model", str(hand_model_file), "--no-viewer", "--out",
            str(out), "--no-stdin", "--status-every", "0", "--json"]  # fmt: skip
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    row = json.loads(result.output.strip().splitlines()[-1])
    assert row["stopped_by"] == "source" and row["frames"] == 621
    ds = DexshareDataset(out)
    assert len(ds.episodes) == 1 and ds.episodes[0].length == 621 and ds.fps == 30
    kp = np.asarray(ds.episode(0)["observation.hand_keypoints"])
    present = np.all(np.isfinite(kp), axis=1)
    assert present.mean() >= 0.95, present.mean()
    assert ds.episodes[0].mode == "human" and np.all(np.asarray(ds.episode(0)["gamma"]) == 0.0)
    a = np.asarray(ds.episode(0)["action"])
    assert np.abs(a[:, :3]).sum() > 0.05  # the wrist really moved with the recorded hand


def test_cli_gamma_typed_on_stdin_lands_in_the_dataset(hand_video_file, hand_model_file, tmp_path, quick_agent):
    """A real process, fed γ commands on stdin while it runs; the recorded gamma column shows the change."""
    ckpt = quick_agent.agent.save(tmp_path / "agent")
    out = tmp_path / "ds"
    cmd = [sys.executable, "-m", "dexshare.cli", "teleop", "--source", str(hand_video_file), "--model",
           str(hand_model_file), "--agent", str(ckpt), "--gamma", "0", "--no-viewer", "--out", str(out),
           "--status-every", "10", "--max-frames", "400", "--json"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdin is not None and proc.stderr is not None and proc.stdout is not None
    seen: list[int] = []
    sent: dict[str, int] = {}

    def read_status() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            if line.startswith("[teleop] frame "):
                seen.append(int(line.split()[2]))

    threading.Thread(target=read_status, daemon=True).start()
    deadline = time.monotonic() + 240
    for command, after in (("0.6", 30), ("q", 90)):
        while (not seen or seen[-1] < after) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        proc.stdin.write(command + "\n")
        proc.stdin.flush()
        sent[command] = seen[-1] if seen else -1
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, stdout
    row = json.loads(stdout.strip().splitlines()[-1])
    assert row["stopped_by"] == "command" and row["gamma_commands"] == ["0.6", "q"]
    ds = DexshareDataset(out)
    g = np.asarray(ds.episode(0)["gamma"]).reshape(-1)
    lost = np.asarray(ds.episode(0)[TRACKING_LOST]).reshape(-1) > 0
    assert len(g) == row["frames"] < 400 and len(g) >= sent["q"]
    first = int(np.flatnonzero(g > 0)[0])
    assert first >= sent["0.6"]  # γ was 0 until the command arrived...
    np.testing.assert_allclose(g[:first], 0.0)
    np.testing.assert_allclose(g[first:][~lost[first:]], 0.6)  # ...and 0.6 after it (held frames: 0)
    assert ds.episodes[0].mode == "shared"


def test_cli_teleop_with_the_viewer_on_loopback(hand_video_file, hand_model_file, tmp_path):
    args = ["teleop", "--source", str(hand_video_file), "--model", str(hand_model_file), "--out",
            str(tmp_path / "ds"), "--no-stdin", "--max-frames", "15", "--json"]  # fmt: skip
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output + result.stderr
    assert "http://127.0.0.1:" in result.stderr
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert row["viewer"] is True and row["frames"] == 15


# ---------------------------------------------------------------------------------------------- the view thread
def test_async_view_draws_the_newest_frame_and_counts_the_rest():
    import dexshare
    from dexshare.teleop import AsyncView
    from dexshare.viz import HandView, ViewFrame

    robot = dexshare.load_robot("allegro_right")
    frames = [ViewFrame(robot.lower + (robot.upper - robot.lower) * s, robot.neutral()) for s in np.linspace(0, 1, 40)]
    view = HandView(robot)
    drawer = AsyncView(view)
    for f in frames:
        drawer.submit(f)
    drawer.close()
    assert drawer.drawn + drawer.replaced == len(frames) and drawer.drawn >= 1
    reference = HandView(robot)
    reference.update(frames[-1].q_human, frames[-1].q_shared)
    assert view._last.keys() == reference._last.keys()
    for key, T in reference._last.items():  # what is on screen is the last frame
        np.testing.assert_allclose(view._last[key], T)


def test_async_view_counts_a_viewer_that_disconnects_and_raises_other_errors():
    """A dead server is counted and forgotten-sent; a bug is raised in the loop.

    Planted defects caught: counting nothing (errors == 0), stopping after the first failure (the second frame is
    not tried: errors == 1), not calling ``forget_sent`` (``view._last`` keeps the transforms the server never
    got), or swallowing a non-server error.
    """
    import os
    import signal

    import dexshare
    from dexshare.teleop import AsyncView
    from dexshare.viz import HandView, MeshcatServer, ViewFrame
    from dexshare.viz.scene import MeshcatScene

    robot = dexshare.load_robot("allegro_right")
    server = MeshcatServer()
    view = HandView(robot, sink=MeshcatScene(server.zmq_url, timeout=0.3))
    os.kill(server.pid, signal.SIGKILL)
    server.process.wait()
    drawer = AsyncView(view)
    drawer.submit(ViewFrame(robot.upper, robot.lower))
    deadline = time.monotonic() + 5.0
    while drawer.errors < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    drawer.submit(ViewFrame(robot.lower, robot.upper))
    drawer.close()
    assert drawer.errors == 2 and drawer.drawn == 0
    assert view._last == {}
    server.close()

    def broken(*args: object, **kw: object) -> None:
        raise ValueError("a bug in drawing")

    offline = HandView(robot)
    offline.update = broken  # type: ignore[method-assign]
    drawer = AsyncView(offline)
    drawer.submit(ViewFrame(robot.upper, robot.lower))
    with pytest.raises(ViewerServerError, match="stopped drawing"):
        drawer.close()


def test_public_names_exist():
    import dexshare
    import dexshare.teleop as teleop

    for name in teleop.__all__:
        assert getattr(teleop, name) is not None, name
    assert dexshare.TeleopSession is TeleopSession and teleop.LiveRatio is LiveRatio


def test_auto_gamma_follows_the_adaptive_ratio(human_keypoints_file, quick_agent):
    from dexshare.blend import AdaptiveRatio

    task = make_teleop_task("hand_pick_place", 30)
    scale = np.maximum(quick_agent.agent.action_norm.scale, 1e-6)
    ratio = LiveRatio("auto", adaptive=AdaptiveRatio(0.5, scale=scale), agent_available=True)
    kp = np.load(human_keypoints_file, mmap_mode="r")[:25]
    session = TeleopSession(keypoint_frames(kp, fps=30.0), "allegro_right", task, DiffusionBlender(quick_agent.agent),
                            ratio, quick_agent.agent)  # fmt: skip
    steps: list = []
    session.run(steps.append)
    requested = [s.gamma_requested for s in steps]
    assert requested[0] == 0.5 and len(set(np.round(requested, 6))) > 3  # updated from the angle every step
    assert all(0.0 <= g <= 1.0 for g in requested)
    for s in steps:  # the effective ratio is the diffusion blender's k / K for the requested γ
        assert s.gamma == pytest.approx(np.floor(s.gamma_requested * 50 + 0.5) / 50)


def test_cli_camera_that_does_not_open_writes_nothing(hand_model_file, tmp_path):
    out = tmp_path / "never"
    result = CliRunner().invoke(main, ["teleop", "--source", "9", "--model", str(hand_model_file), "--no-viewer",
                                       "--no-stdin", "--out", str(out)])  # fmt: skip
    assert result.exit_code != 0 and "VideoSourceError" in result.output and "camera 9" in result.output
    assert not out.exists()


# ---------------------------------------------------------------------------------------- stateful agent, Ctrl-C
@pytest.fixture(scope="module")
def two_state_agent():
    """A real 2-state DiffusionAgent (the loop's default history) fitted briefly on scripted-expert rollouts."""
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.learn.quick_agent import expert_demos

    task = make_teleop_task("hand_pick_place", 30, horizon=60)
    s, a, ends, _ = expert_demos(task, episodes=1, seed=0)
    agent = DiffusionAgent(DiffusionConfig(obs_horizon=2, hidden=32, steps=20, warmup_steps=5, batch_size=32))
    agent.fit(s, a, ends)
    return agent


def test_stateful_agent_sees_every_state_across_a_dropout(human_keypoints_file, two_state_agent):
    """Lost frames skip the blend's effect, not the agent's history: it stays the consecutive states."""
    task = make_teleop_task("hand_pick_place", 30)
    session = TeleopSession(
        _frames_with_gaps(human_keypoints_file, n=12, lost=range(4, 7)), "allegro_right", task,
        DiffusionBlender(two_state_agent), LiveRatio(0.5, agent_available=True), two_state_agent,
    )  # fmt: skip
    obs = session.reset()
    inputs = []
    for frame in _frames_with_gaps(human_keypoints_file, n=12, lost=range(4, 7)):
        inputs.append(obs)
        step = session.step(frame)
        history = two_state_agent.history
        assert history is not None
        expected = np.stack([inputs[-2] if len(inputs) > 1 else inputs[-1], inputs[-1]])
        np.testing.assert_array_equal(history, expected, err_msg=f"frame {frame.index} (held={step.held})")
        obs = step.obs
    assert sum(1 for f in range(12) if f in range(4, 7)) == 3


def _interrupting(frames, at, times=1):
    """The frames, sending this process SIGINT (a real Ctrl-C) ``times`` times when frame ``at`` is produced."""
    import os
    import signal

    for f in frames:
        if f.index == at:
            for _ in range(times):
                os.kill(os.getpid(), signal.SIGINT)
        yield f


@pytest.mark.parametrize("times", [1, 2])
def test_ctrl_c_commits_the_episode_as_unsuccessful_or_drops_it(human_keypoints_file, tmp_path, times):
    task = make_teleop_task("hand_pick_place", 30)
    feats = teleop_features(task)
    with DatasetWriter(tmp_path / "ds", fps=30, features=feats, robot_type="allegro_right") as w:
        first = TeleopSession(
            keypoint_frames(np.load(human_keypoints_file)[:5], fps=30.0), "allegro_right", task,
            IdentityBlender(task.action_size), LiveRatio(0.0), recorder=w,
            config=TeleopConfig(end_on_success=False),
        ).run()  # fmt: skip
        assert first.episode is not None and first.stopped_by == "source"
        frames = keypoint_frames(np.load(human_keypoints_file)[:40], fps=30.0)
        session = TeleopSession(
            _interrupting(frames, at=8, times=times), "allegro_right", task, IdentityBlender(task.action_size),
            LiveRatio(0.0), recorder=w, config=TeleopConfig(end_on_success=False, pipelined=False),
        )  # fmt: skip  # sequential: the source's SIGINTs land in the loop's thread one by one (a thread's two
        # os.kill calls in a row reach Python's handler as one signal)
        result = session.run()
    assert result.stopped_by == "interrupt" and result.frames < 40
    ds = DexshareDataset(tmp_path / "ds")
    if times == 1:  # ends after the current frame, committed as unsuccessful
        assert result.episode is not None and not result.success and ds.num_episodes == 2
        assert ds.episodes[1].success is False and ds.episodes[1].extra["interrupted"] is True
        assert ds.episodes[1].length == result.frames
    else:  # a second Ctrl-C: dropped, and said so; the committed episode is kept
        assert result.episode is None and result.info["dropped_frames"] == result.frames
        assert ds.num_episodes == 1 and ds.episodes[0].length == 5


def test_cli_teleop_ctrl_c_commits_the_episode(hand_video_file, hand_model_file, tmp_path):
    """A real SIGINT to a real ``dexshare teleop`` process: the episode is committed as unsuccessful."""
    import signal

    out = tmp_path / "ds"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dexshare.cli", "teleop", "--source", str(hand_video_file), "--model",
         str(hand_model_file), "--no-viewer", "--no-stdin", "--status-every", "5", "--out", str(out), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    assert proc.stderr is not None
    for line in proc.stderr:  # wait until frames are flowing
        if line.startswith("[teleop] frame 10 "):
            break
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    row = json.loads(stdout.strip().splitlines()[-1])
    assert row["stopped_by"] == "interrupt" and row["success"] is False and "committed as unsuccessful" in stderr
    ds = DexshareDataset(out)
    assert ds.num_episodes == 1 and ds.episodes[0].extra["interrupted"] is True
    assert ds.episodes[0].length == row["frames"] < 621
