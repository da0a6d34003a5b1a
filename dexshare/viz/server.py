"""A meshcat server that listens on 127.0.0.1 only.

meshcat 0.3.2's ``ZMQWebSocketBridge`` binds its ZeroMQ socket to the host it is given (127.0.0.1 by default) but
starts its web server with ``tornado.web.Application.listen(port)``, which listens on every interface. The bridge
here is the same meshcat server with the web server's listening address fixed to 127.0.0.1, run as a subprocess
(``python -m dexshare.viz.server``) exactly as meshcat runs its own.

**The server dies with its parent.** The parent keeps the write end of a pipe whose read end the server
watches (``--parent-fd``); the kernel closes it when the parent exits in any way (``close()``, an exception,
SIGTERM, SIGKILL), the server reads end-of-file, removes its log file and exits. So no server is left
listening on 127.0.0.1 and no ``dexshare-meshcat-*.log`` is left in the temp folder; :meth:`MeshcatServer.close`
removes the log too.

**Batches, dropped for a slow tab.** A ``batch`` request (:class:`~dexshare.viz.scene.MeshcatScene`: one per
view update) holds several meshcat commands; the server applies them to its scene tree in order, as meshcat does
each one, and answers once. Each browser tab (websocket) gets the batch unless it has not yet taken the previous
one (tornado's write of its last message is still pending: the tab, or the network to it, is slow): then the
batch is dropped for that tab, never queued, and counted; the paths it touched are remembered, and the next batch
the tab can take is preceded by their current state from the tree, so the tab catches up on the newest scene,
not on the frames it missed. ``dexshare_stats`` answers the counters as JSON (``batches``, ``dropped``).
"""

from __future__ import annotations

import atexit
import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from dexshare.errors import ViewerServerError
from dexshare.extras import require

LOOPBACK = "127.0.0.1"


def _loopback_bridge(**kwargs: Any) -> Any:
    """A meshcat ``ZMQWebSocketBridge`` whose web server and ZeroMQ socket listen on 127.0.0.1 only."""
    require("meshcat", extra="viz")  # tornado comes with meshcat
    import tornado.web
    from meshcat.servers import zmqserver

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kw: Any) -> Any:
            return super().listen(port, LOOPBACK, **kw)

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def __init__(self, **kw: Any) -> None:
            super().__init__(**kw)
            self.stats = {"batches": 0, "dropped": 0}

        def handle_zmq(self, frames: list[bytes]) -> None:
            if frames and frames[0] == b"batch":
                self.zmq_socket.send(_handle_batch(self, frames[1:]))
            elif frames and frames[0] == b"dexshare_stats":
                import json

                self.zmq_socket.send(json.dumps(self.stats).encode())
            else:
                super().handle_zmq(frames)

        def make_app(self) -> tornado.web.Application:
            static = {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}
            return LoopbackApplication(
                [
                    (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache, static),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return LoopbackBridge(host=LOOPBACK, **kwargs)


def _handle_batch(bridge: Any, frames: list[bytes]) -> bytes:
    """Apply a batch's commands to ``bridge``'s tree and send it to every tab ready for it; the reply to send."""
    import tornado.websocket
    from meshcat.servers.zmqserver import MESHCAT_COMMANDS, SceneTree, find_node

    kinds = [frames[i].decode("utf-8", "replace") for i in range(0, len(frames), 3)]
    if len(frames) % 3 or any(k not in MESHCAT_COMMANDS for k in kinds):
        return b"error: a batch is (kind, path, data) triples, kinds: " + ", ".join(MESHCAT_COMMANDS).encode()
    forward: list[tuple[str, bytes]] = []
    paths: set[tuple[str, ...]] = set()
    for i, cmd in zip(range(0, len(frames), 3), kinds, strict=True):
        data = frames[i + 2]
        path = [p for p in frames[i + 1].decode("utf-8").split("/") if p]
        node = find_node(bridge.tree, path)
        if not (cmd == "set_object" and node.object and node.object == data):  # meshcat's object cache
            forward.append((cmd, data))
            paths.add(tuple(path))
        if cmd == "set_transform":
            node.transform = data
        elif cmd == "set_object":
            node.object, node.properties = data, []
        elif cmd == "set_property":
            node.properties.append(data)
        elif cmd == "set_animation":
            node.animation = data
        elif path:  # delete
            parent = find_node(bridge.tree, path[:-1])
            if path[-1] in parent:
                del parent[path[-1]]
        else:
            bridge.tree = SceneTree()
    bridge.stats["batches"] += 1
    for ws in list(bridge.websocket_pool):
        state = ws.__dict__.setdefault("dexshare", {"stale": set(), "missed": [], "pending": None})
        if state["pending"] is not None and not state["pending"].done():
            # The tab has not taken the last batch yet: drop this one, never queue it. Deletes and animations
            # are events, not a node's state, so they are kept (in order) for the catch-up.
            state["stale"] |= paths
            state["missed"] += [d for c, d in forward if c in ("delete", "set_animation")]
            bridge.stats["dropped"] += 1
            continue
        messages: list[bytes] = state["missed"]
        for path in sorted(state["stale"] - paths):  # the catch-up: the current state of what it missed
            node = find_node(bridge.tree, list(path))
            messages += [m for m in (node.object, *node.properties, node.transform) if m is not None]
        messages += [d for _, d in forward]
        state["stale"], state["missed"] = set(), []
        try:
            for m in messages:
                state["pending"] = ws.write_message(m, binary=True)
        except tornado.websocket.WebSocketClosedError:
            continue  # the tab went away; tornado's on_close removes it from the pool
    return b"ok"


class MeshcatServer:
    """A meshcat server subprocess on 127.0.0.1 (its web page and its ZeroMQ command socket).

    Open :attr:`web_url` in a browser to watch; a :class:`~dexshare.viz.HandView` sends commands to
    :attr:`zmq_url`. Use as a context manager, or call :meth:`close`; the process is also killed at exit.

    Args:
        timeout: seconds to wait for the server to report its addresses.

    Raises:
        ViewerServerError: the server process exited or did not report its addresses in time.

    """

    def __init__(self, timeout: float = 30.0) -> None:
        self._log = tempfile.NamedTemporaryFile(prefix="dexshare-meshcat-", suffix=".log", delete=False)
        self.log_path = Path(self._log.name)
        env = dict(os.environ)
        # The server exits when this pipe's write end closes: only this process holds it (not inheritable).
        watch_r, self._lifeline = os.pipe()
        try:
            self.process = subprocess.Popen(
                [
                    sys.executable,
                    "-u",
                    "-m",
                    "dexshare.viz.server",
                    "--parent-fd",
                    str(watch_r),
                    "--log",
                    str(self.log_path),
                ],
                stdout=subprocess.PIPE,
                stderr=self._log,
                stdin=subprocess.DEVNULL,
                env=env,
                start_new_session=True,
                pass_fds=(watch_r,),
            )
        except BaseException:
            os.close(self._lifeline)
            self._log.close()
            self.log_path.unlink(missing_ok=True)
            raise
        finally:
            os.close(watch_r)
        atexit.register(self.close)
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        stdout = self.process.stdout
        if stdout is None:  # Popen(stdout=PIPE) always sets it
            raise ViewerServerError("the meshcat server process has no stdout pipe")
        buffer = b""
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if self.process.poll() is not None or remaining <= 0:
                why = "exited" if self.process.poll() is not None else f"gave no address within {timeout:.0f} s"
                tail = self._log_tail()
                self.close()
                raise ViewerServerError(f"the meshcat server {why}; its log: {tail}")
            ready, _, _ = select.select([stdout], [], [], min(remaining, 0.5))
            if ready:  # raw reads: a buffered readline would hide the second line from select()
                buffer += os.read(stdout.fileno(), 4096)
                *lines, buffer = buffer.split(b"\n")
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    def _log_tail(self, n: int = 2000) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-n:] or "(empty)"
        except OSError:
            return "(unreadable)"

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return int(self.process.pid)

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server process and remove its log file (idempotent)."""
        if self._lifeline >= 0:
            os.close(self._lifeline)
            self._lifeline = -1
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        self._log.close()
        self.log_path.unlink(missing_ok=True)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"MeshcatServer(web_url={self.web_url!r}, zmq_url={self.zmq_url!r}, running={self.running})"


def _exit_with_parent(parent_fd: int, log: Path | None) -> None:
    """Exit (removing ``log``) when the parent's end of the pipe ``parent_fd`` closes, or on SIGTERM."""
    import signal
    import threading

    def leave(*_: object) -> None:
        if log is not None:
            log.unlink(missing_ok=True)
        os._exit(0)

    def watch() -> None:
        try:
            while os.read(parent_fd, 64):
                pass
        except OSError:
            pass
        leave()

    signal.signal(signal.SIGTERM, leave)
    threading.Thread(target=watch, name="dexshare-parent-watch", daemon=True).start()


def main(argv: list[str] | None = None) -> None:
    """Run the loopback meshcat server; print ``zmq_url=...`` and ``web_url=...`` on stdout, then serve.

    ``--parent-fd N``: exit when that pipe reaches end-of-file (the parent died); ``--log PATH``: the log
    file to remove on exit.
    """
    import argparse

    parser = argparse.ArgumentParser(prog="python -m dexshare.viz.server")
    parser.add_argument("--parent-fd", type=int, default=None)
    parser.add_argument("--log", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.parent_fd is not None:
        _exit_with_parent(args.parent_fd, args.log)
    bridge = _loopback_bridge()
    sys.stdout.write(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}\n")
    sys.stdout.flush()
    # Everything the server prints later (connections, port retries) goes to the log, not the parent's pipe.
    sys.stdout = sys.stderr
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
