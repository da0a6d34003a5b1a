"""Live viewing: real-time playback on a running view, and the update-rate measurement behind ``bench viz``."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidViewInputError, ViewerServerError

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel
    from dexshare.viz.view import HandView, ViewFrame


def play(view: HandView, frames: Sequence[ViewFrame], fps: float | None = None) -> float:
    """Draw ``frames`` one by one on ``view`` at ``fps`` (default ``view.config.fps``); return the achieved rate [Hz].

    The rate is paced with a monotonic clock; a frame that takes longer than its slot is not skipped.
    """
    rate = float(fps or view.config.fps)
    if not 0 < rate <= 1000:
        raise InvalidViewInputError("fps", rate, "a frame rate in (0, 1000] Hz")
    if len(frames) == 0:
        raise InvalidViewInputError("frames", frames, "at least one ViewFrame")
    t0 = time.monotonic()
    for i, f in enumerate(frames):
        view.update(f.q_human, f.q_shared, f.keypoints, f.T_world_wrist, f.T_world_wrist_shared, f.objects)
        wait = t0 + (i + 1) / rate - time.monotonic()
        if wait > 0:
            time.sleep(wait)
    elapsed = time.monotonic() - t0
    return len(frames) / elapsed if elapsed > 0 else float("inf")


class WebsocketCounter:
    """A websocket client of a meshcat server, in a thread, that counts the scene messages it receives.

    It stands in for a browser tab: with a client connected, the server forwards every command it gets.
    """

    def __init__(self, web_url: str, timeout: float = 10.0) -> None:
        host = web_url.split("//", 1)[-1].split("/", 1)[0]
        self.url = f"ws://{host}/"
        self.received = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._conn: Any = None
        self._connected = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="dexshare-ws-client", daemon=True)
        self._thread.start()
        if not self._connected.wait(timeout) or self._error is not None:
            raise ViewerServerError(f"cannot connect a websocket client to {self.url}: {self._error or 'timed out'}")

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # reported to the constructor's caller through self._error
            self._error = exc
            self._connected.set()

    async def _main(self) -> None:
        import tornado.websocket

        self._loop = asyncio.get_running_loop()
        self._conn = await tornado.websocket.websocket_connect(self.url, max_message_size=256 * 1024 * 1024)
        self._connected.set()
        while True:
            msg = await self._conn.read_message()
            if msg is None:
                return
            self.received += 1

    def wait_for(self, count: int, timeout: float = 10.0) -> bool:
        """Wait until at least ``count`` messages arrived; whether they did."""
        deadline = time.monotonic() + timeout
        while self.received < count and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.received >= count

    def close(self) -> None:
        """Close the connection and end the thread."""
        if self._loop is not None and self._conn is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._conn.close)
        self._thread.join(timeout=5)


@dataclass(frozen=True)
class UpdateRate:
    """Result of :func:`measure_update_rate`.

    Attributes:
        updates: updates timed.
        updates_per_s: updates per second (each draws both hands and the skeleton).
        ms_per_update: mean time per update [ms]; ms_p95: its 95th percentile.
        commands_per_update: meshcat commands sent per update (transforms that changed).
        client_messages: messages the websocket client received (initial scene included).
        client_expected: messages it should have received (initial scene + every command sent after it connected).

    """

    updates: int
    updates_per_s: float
    ms_per_update: float
    ms_p95: float
    commands_per_update: float
    client_messages: int
    client_expected: int


def measure_update_rate(robot: RobotModel, updates: int = 300, *, seed: int = 0) -> UpdateRate:
    """Time :meth:`HandView.update` against a local meshcat server (127.0.0.1) with a websocket client attached.

    Each update draws new random in-limit joints for both hands, a moving wrist and new keypoints, so every
    transform changes (the worst case).
    """
    from dexshare.robot import load_robot
    from dexshare.viz.server import MeshcatServer
    from dexshare.viz.view import HandView

    if isinstance(updates, bool) or not isinstance(updates, int) or updates < 1:
        raise InvalidViewInputError("updates", updates, "a positive integer")
    rng = np.random.default_rng(seed)
    human = load_robot("human_hand")
    kp_frames = sorted(human.config.keypoints, key=lambda f: human.config.keypoints[f])
    inputs = []
    for i in range(updates):
        T = np.eye(4)
        T[:3, 3] = [0.02 * np.sin(0.1 * i), 0.02 * np.cos(0.1 * i), 0.0]
        kp = human.frame_positions(human.random_q(rng), kp_frames)
        inputs.append((robot.random_q(rng), robot.random_q(rng), kp, T))
    with MeshcatServer() as server:
        client = WebsocketCounter(server.web_url)
        try:
            view = HandView(robot, server=server)
            try:
                # The client connected before the view: it receives the server's (empty) scene, then everything.
                base = view.sink.sent
                times = np.empty(updates)
                for i, (qh, qs, kp, T) in enumerate(inputs):
                    t0 = time.perf_counter()
                    view.update(q_human=qh, q_shared=qs, keypoints=kp, T_world_wrist=T)
                    times[i] = time.perf_counter() - t0
                commands = view.sink.sent - base
                expected = view.sink.sent
                client.wait_for(expected, timeout=10.0)
            finally:
                view.close()
        finally:
            client.close()
    return UpdateRate(
        updates=updates,
        updates_per_s=float(updates / times.sum()),
        ms_per_update=float(times.mean() * 1e3),
        ms_p95=float(np.percentile(times, 95) * 1e3),
        commands_per_update=commands / updates,
        client_messages=client.received,
        client_expected=expected,
    )
