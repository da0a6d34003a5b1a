"""The pipelined live loop: same commands as the sequential one, a source that stalls or sends frames out of order,
no thread left after SIGINT / SIGTERM, batched view updates dropped (never queued) for a slow tab."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from dexshare.blend import IdentityBlender
from dexshare.errors import InvalidFieldError
from dexshare.hand.estimator import HandFrame
from dexshare.retarget.pipeline import keypoint_frames
from dexshare.teleop import LiveRatio, TeleopConfig, TeleopSession, make_teleop_task
from dexshare.teleop.feed import FrameFeed

ROOT = Path(__file__).resolve().parents[1]
PREFIX = 45  # frames of the shared video: both loops take about 2 s each here


def _video_commands(video: Path, model: Path, pipelined: bool) -> tuple[list[int], np.ndarray, np.ndarray]:
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator

    est = MediaPipeHandEstimator(video, model_path=str(model), max_frames=PREFIX, pipelined=pipelined)
    task = make_teleop_task("hand_pick_place", 30)
    config = TeleopConfig(end_on_success=False, pipelined=pipelined, stall_after=30.0)
    steps = []
    names: set[str] = set()

    def on_step(step: object) -> None:
        steps.append(step)
        names.update(t.name for t in threading.enumerate())

    try:
        session = TeleopSession(est, "allegro_right", task, IdentityBlender(task.action_size), LiveRatio(0.0),
                                config=config)  # fmt: skip
        result = session.run(on_step)
    finally:
        est.close()
    assert result.frames == PREFIX and result.info["events"] == {"stalled": 0, "out_of_order": 0}
    # MediaPipe's stream is produced by its own threads: the loop adds none for it (one more hand-off, one more
    # thread waiting for the GIL); the sequential loop runs none at all
    assert ("dexshare-detect" in names) == pipelined and "dexshare-teleop-source" not in names
    return [s.frame for s in steps], np.stack([s.a_s for s in steps]), np.stack([s.obs for s in steps])


def test_pipelined_loop_sends_the_sequential_loops_commands_bit_for_bit(hand_video_file, hand_model_file):
    """MediaPipe in its threads + the source in its own thread vs everything in one thread, on the shared video.

    Bit for bit (no tolerance): the same frames reach the same deterministic stages in the same order; only the
    threads differ. Planted defects caught: a frame dropped or reordered between the threads (indices differ), a
    frame's keypoints paired with another frame's timestamp (the One-Euro filter's output differs), a
    hold frame inserted without a stall (stall_after is 30 s here: the events would not be zero).
    """
    idx_seq, a_seq, obs_seq = _video_commands(hand_video_file, hand_model_file, pipelined=False)
    idx_pipe, a_pipe, obs_pipe = _video_commands(hand_video_file, hand_model_file, pipelined=True)
    assert idx_seq == idx_pipe == list(range(PREFIX))
    assert np.array_equal(a_seq, a_pipe) and np.array_equal(obs_seq, obs_pipe)
    assert np.ptp(a_seq[:, 6:], axis=0).max() > 0.05  # the fingers did move: not a comparison of constants


def test_overlapped_retargeting_of_the_video_is_the_sequential_one_bit_for_bit(hand_video_file, hand_model_file):
    """``RetargetPipeline.run(overlap=True)`` on the pipelined estimator vs ``overlap=False`` on the sequential one.

    Planted defects caught: a frame dropped, repeated or reordered by the threads (the indices differ), a result
    converted for the wrong frame (the joints differ).
    """
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
    from dexshare.retarget import RetargetPipeline, load_retargeter

    runs = []
    for pipelined in (False, True):
        est = MediaPipeHandEstimator(hand_video_file, model_path=str(hand_model_file), max_frames=PREFIX,
                                     pipelined=pipelined)  # fmt: skip
        try:
            pipe = RetargetPipeline(load_retargeter("allegro_right"))
            runs.append(list(pipe.run(est.frames(), overlap=pipelined)))
        finally:
            est.close()
    seq, over = runs
    assert [s.frame for s in seq] == [s.frame for s in over] == list(range(PREFIX))
    assert np.array_equal(np.stack([s.q for s in seq]), np.stack([s.q for s in over]))
    assert np.array_equal(np.stack([s.action for s in seq]), np.stack([s.action for s in over]))


def _stalling(frames: Iterator[HandFrame], at: int, seconds: float) -> Iterator[HandFrame]:
    for f in frames:
        if f.index == at:
            time.sleep(seconds)
        yield f


def _session(source: object, **config: object) -> TeleopSession:
    task = make_teleop_task("hand_pick_place", 30)
    return TeleopSession(source, "allegro_right", task, IdentityBlender(task.action_size), LiveRatio(0.0),  # type: ignore[arg-type]
                         config=TeleopConfig(end_on_success=False, **config))  # fmt: skip


def test_a_stalled_source_holds_the_last_command_at_the_loops_rate(human_keypoints_file):
    """A source that stops for 0.6 s: the loop goes on with held commands, one per control period, counted.

    Planted defects caught: waiting for the source (no hold frame: stalled == 0), holding with a non-zero wrist
    delta or a different finger command, or pacing hold frames faster or slower than the control period (the
    count is not about (0.6 - stall_after) x 30 Hz).
    """
    frames = keypoint_frames(np.load(human_keypoints_file)[:20], fps=30.0)
    steps = []
    t_hold: list[float] = []

    def on_step(step: object) -> None:
        steps.append(step)
        if getattr(step, "info", {}).get("event") == "stalled":
            t_hold.append(time.monotonic())

    result = _session(_stalling(frames, at=10, seconds=0.6), stall_after=0.1).run(on_step)
    held = [s for s in steps if s.info.get("event") == "stalled"]
    assert result.frames == 20 + len(held) and result.info["events"]["stalled"] == len(held)
    assert 10 <= len(held) <= 17  # (0.6 - 0.1) s x 30 Hz = 15, the loop's own time per step aside
    before = next(s for s in steps if s.frame == 9)
    for s in held:
        assert s.held and s.frame == -1 and np.array_equal(s.a_s[:6], np.zeros(6))
        np.testing.assert_array_equal(s.a_s[6:], before.a_s[6:])
    gaps = np.diff(t_hold)
    assert np.median(gaps) == pytest.approx(1 / 30, abs=0.012)
    assert [s.frame for s in steps if s.frame >= 0] == list(range(20))


def test_a_frame_out_of_order_is_not_used_and_is_counted(human_keypoints_file):
    """Frame 7 arrives again after frame 8 (a camera driver's replay): it becomes a held step, counted.

    Planted defects caught: retargeting the old frame (its keypoints would move the fingers back), not counting
    it, or dropping the step (the loop's rate would change: 13 steps expected for 13 frames).
    """
    frames = list(keypoint_frames(np.load(human_keypoints_file)[:12], fps=30.0))
    source = [*frames[:9], frames[7], *frames[9:]]
    steps = []
    result = _session(source).run(steps.append)
    assert result.frames == 13 and result.info["events"] == {"stalled": 0, "out_of_order": 1}
    replay = steps[9]
    assert replay.info["event"] == "out_of_order" and replay.held
    np.testing.assert_array_equal(replay.a_s[6:], steps[8].a_s[6:])
    assert [s.frame for s in steps] == [*range(9), -1, 9, 10, 11]


def test_feed_rejects_a_stall_time_within_one_period():
    with pytest.raises(InvalidFieldError, match="stall_after"):
        FrameFeed(iter([]), 30.0, 0.01)


def _dexshare_threads() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith("dexshare-") and t.is_alive()]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_no_thread_is_left_after_a_signal(hand_video_file, hand_model_file, sig):
    """SIGINT or SIGTERM while MediaPipe, the decoder and the source threads run: the episode ends, none is left.

    Planted defects caught: SIGTERM not handled (the test process would die), a thread not joined at the end
    (the decode, detect or source thread is still alive when run() returns).
    """
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator

    before = _dexshare_threads()
    est = MediaPipeHandEstimator(hand_video_file, model_path=str(hand_model_file), max_frames=200)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), sig))
    try:
        timer.start()
        result = _session(est).run()
    finally:
        timer.cancel()
        est.close()
    assert result.stopped_by == "interrupt" and 0 < result.frames < 200
    assert _dexshare_threads() == before


def test_cli_teleop_sigterm_leaves_no_process_or_thread(hand_video_file, hand_model_file, tmp_path):
    """A real SIGTERM to ``dexshare teleop``: it commits the episode and exits by itself (no stuck thread).

    Planted defect caught: a non-daemon or unjoined thread keeps the process alive after main returns (the wait
    times out), or SIGTERM kills it before the commit (no episode, return code -15).
    """
    cmd = [sys.executable, "-m", "dexshare.cli", "teleop", "--source", str(hand_video_file), "--model",
           str(hand_model_file), "--out", str(tmp_path / "ds"), "--no-viewer", "--no-stdin", "--json"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (tmp_path / "ds").exists():
            time.sleep(0.1)
        time.sleep(1.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    import json

    row = json.loads(out.strip().splitlines()[-1])
    assert row["stopped_by"] == "interrupt" and row["episode"] == 0 and row["frames"] > 0


def _raw_websocket(web_url: str) -> socket.socket:
    """A websocket that completes the handshake and then never reads: a browser tab that stopped taking data."""
    host, port = web_url.split("//", 1)[1].split("/", 1)[0].split(":")
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # before connecting: a small receive window
    s.connect((host, int(port)))
    s.sendall(
        b"GET / HTTP/1.1\r\nHost: " + host.encode() + b"\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    reply = b""
    while b"\r\n\r\n" not in reply:
        reply += s.recv(1)
    assert b" 101 " in reply
    return s


def _drain(s: socket.socket, idle: float = 0.5) -> bytes:
    """Everything the socket receives until it is quiet for ``idle`` seconds."""
    s.settimeout(idle)
    data = b""
    while True:
        try:
            chunk = s.recv(1 << 20)
        except TimeoutError:
            return data
        if not chunk:
            return data
        data += chunk


_buffer = bytearray()


def _transforms(data: bytes) -> dict[str, np.ndarray]:
    """The last ``set_transform`` per path among the websocket frames in ``data`` (and those left before it)."""
    import umsgpack

    _buffer.extend(data)
    out: dict[str, np.ndarray] = {}
    i = 0
    while i + 2 <= len(_buffer):
        n, head = _buffer[i + 1] & 0x7F, 2
        if n == 126:
            n, head = int.from_bytes(_buffer[i + 2 : i + 4], "big"), 4
        elif n == 127:
            n, head = int.from_bytes(_buffer[i + 2 : i + 10], "big"), 10
        if i + head + n > len(_buffer):
            break
        msg = umsgpack.unpackb(bytes(_buffer[i + head : i + head + n]))
        if msg.get("type") == "set_transform":
            out[msg["path"]] = np.asarray(msg["matrix"], dtype=float).reshape(4, 4).T
        i += head + n
    del _buffer[:i]
    return out


def test_a_slow_tab_gets_batches_dropped_not_queued_and_catches_up_on_the_newest_state():
    """One tab never reads, another reads everything: the server drops batches for the first only.

    Planted defects caught: queueing for the slow tab (dropped == 0 while its socket is full), dropping for the
    reading tab too (it would not receive every command), one request per command instead of one per update
    (batches != updates), or no catch-up (the slow tab keeps an old pose of the white hand, which the last update
    does not move).
    """
    import dexshare
    from dexshare.viz import HandView, MeshcatServer
    from dexshare.viz.live import WebsocketCounter

    robot = dexshare.load_robot("allegro_right")
    human = dexshare.load_robot("human_hand")
    names = sorted(human.config.keypoints, key=lambda f: human.config.keypoints[f])
    rng = np.random.default_rng(0)
    with MeshcatServer() as server:
        slow = _raw_websocket(server.web_url)
        fast = WebsocketCounter(server.web_url)
        try:
            view = HandView(robot, server=server)
            batches0 = view.sink.batches
            updates = 150
            t0 = time.perf_counter()
            for _ in range(updates):
                q_human, kp = robot.random_q(rng), human.frame_positions(human.random_q(rng), names)
                view.update(q_human=q_human, q_shared=robot.random_q(rng), keypoints=kp, T_world_wrist=np.eye(4))
            seconds = time.perf_counter() - t0
            stats = view.sink.server_stats()
            assert view.sink.batches - batches0 == updates
            assert stats["dropped"] > 0  # the slow tab's socket filled up: its batches were dropped
            assert fast.wait_for(view.sink.sent, timeout=10.0)  # the reading tab got every command
            assert seconds / updates < 0.5  # the view never waited for the slow tab
            shown = _transforms(_drain(slow))  # the tab takes what it was sent ...
            # ... and the next update catches it up: the white hand does not move in it, so only the catch-up
            # brings the white hand's newest pose to this tab
            view.update(q_human=q_human, q_shared=robot.random_q(rng), keypoints=kp, T_world_wrist=np.eye(4))
            view.sink.server_stats()  # a round trip: the batch before it has been written
            shown.update(_transforms(_drain(slow)))
            newest = {f"/meshcat/dexshare/{k}": T for k, T in view._last.items()}
            assert set(newest) <= set(shown)
            for path, T in newest.items():  # what the slow tab shows is the newest frame, every part of it
                np.testing.assert_array_equal(shown[path], T)
        finally:
            fast.close()
            slow.close()


def test_bench_teleop_reports_latency_rates_and_events(hand_video_file, hand_model_file):
    """``bench teleop``'s JSON: the glass-to-command latency includes MediaPipe's inference, the ratios follow.

    Planted defects caught: the capture time stamped after the inference instead of before it (the latency would
    be a few ms, below MediaPipe's time per frame in the loop), the ratios computed from other fields than they
    name, or the events / view counters missing.
    """
    import json

    from click.testing import CliRunner

    from dexshare.cli import main

    args = ["bench", "teleop", "--video", str(hand_video_file), "--model", str(hand_model_file), "--frames", "40",
            "--json"]  # fmt: skip
    out = CliRunner().invoke(main, args, catch_exceptions=False).output
    row = json.loads(out.strip().splitlines()[-1])
    for run in (row["no_viewer"], row["viewer"]):
        # mediapipe_ms is a mean over every frame, the first slow ones included: half of it is a safe floor
        assert (
            run["latency_ms_median"] >= 0.5 * run["mediapipe_ms"] and run["latency_ms_p95"] >= run["latency_ms_median"]
        )
        assert run["ms_p95"] >= run["ms_median"] > 0 and run["events"] == {"stalled": 0, "out_of_order": 0}
    v = row["viewer"]
    assert v["view_frames_drawn"] > 0 and v["view_errors"] == 0
    assert row["p95_over_median_viewer"] == pytest.approx(v["ms_p95"] / v["ms_median"], abs=1e-3)
    assert row["latency_median_over_mediapipe"] == pytest.approx(
        v["latency_ms_median"] / row["mediapipe_raw_ms"], abs=1e-3
    )
    assert row["rate_viewer_over_mediapipe"] == pytest.approx(v["fps"] * row["mediapipe_raw_ms"] / 1000, abs=1e-3)


def test_the_viewer_runs_below_the_loops_priority():
    """The drawing thread and the local meshcat server run 5 nicer than the loop (Linux lets a process lower it).

    Planted defect caught: the drawer or the server left at the loop's priority (niceness unchanged).
    """
    import dexshare
    from dexshare.hand._threads import own_niceness
    from dexshare.teleop import AsyncView
    from dexshare.teleop.viewer import VIEW_NICENESS
    from dexshare.viz import HandView, MeshcatServer, ViewFrame

    robot = dexshare.load_robot("allegro_right")
    mine = own_niceness()
    if mine + VIEW_NICENESS > 19:
        pytest.skip(f"this process already runs at niceness {mine}: nothing can run {VIEW_NICENESS} below it")
    with MeshcatServer() as server:
        view = HandView(robot, server=server)
        drawer = AsyncView(view)
        seen: list[int] = []
        try:
            drawer.submit(ViewFrame(robot.upper, robot.lower))
            tid = drawer._thread.native_id
            assert tid is not None
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline and os.getpriority(os.PRIO_PROCESS, tid) < mine + VIEW_NICENESS:
                time.sleep(0.01)
            seen.append(os.getpriority(os.PRIO_PROCESS, tid))
        finally:
            drawer.close()
        assert drawer.server_lowered is True
        assert os.getpriority(os.PRIO_PROCESS, server.pid) == mine + VIEW_NICENESS
        assert seen == [mine + VIEW_NICENESS] and own_niceness() == mine
