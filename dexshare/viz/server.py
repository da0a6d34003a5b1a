"""A meshcat server that listens on 127.0.0.1 only.

meshcat 0.3.2's ``ZMQWebSocketBridge`` binds its ZeroMQ socket to the host it is given (127.0.0.1 by default) but
starts its web server with ``tornado.web.Application.listen(port)``, which listens on every interface. The bridge
here is the same meshcat server with the web server's listening address fixed to 127.0.0.1, run as a subprocess
(``python -m dexshare.viz.server``) exactly as meshcat runs its own.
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
        def make_app(self) -> tornado.web.Application:
            static = {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}
            return LoopbackApplication(
                [
                    (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache, static),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return LoopbackBridge(host=LOOPBACK, **kwargs)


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
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "dexshare.viz.server"],
            stdout=subprocess.PIPE,
            stderr=self._log,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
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
                self.close()
                raise ViewerServerError(f"the meshcat server {why}; its log: {self._log_tail()}")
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
        """Stop the server process (idempotent)."""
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

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"MeshcatServer(web_url={self.web_url!r}, zmq_url={self.zmq_url!r}, running={self.running})"


def main() -> None:
    """Run the loopback meshcat server; print ``zmq_url=...`` and ``web_url=...`` on stdout, then serve."""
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
