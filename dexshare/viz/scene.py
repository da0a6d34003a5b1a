"""Where a view's meshcat commands go: a :class:`SceneSink`.

Every sink keeps the scene the commands build (per path: the last object, properties and transform; the last
animation), the same bookkeeping the meshcat server does, so that any view can be exported to a static page.
:class:`OfflineScene` only keeps it; :class:`MeshcatScene` also forwards every command to a meshcat server.

**Batches.** Commands sent inside ``with sink.batch():`` are kept at once but delivered together when the block
ends: :class:`MeshcatScene` sends them as one ZeroMQ request (``batch``, then kind, path and data per command),
which dexshare's own server (:mod:`dexshare.viz.server`) applies in order and acknowledges once. A server that
does not know ``batch`` (meshcat's own) answers ``error: unrecognized``; the scene then delivers the same
commands one by one, and every later batch too.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dexshare.errors import ViewerServerError, VizError
from dexshare.extras import require

_COMMANDS = ("set_object", "set_transform", "set_property", "set_animation", "delete")
#: The first frame of a batched request (the kind, path and data of each command follow).
BATCH = b"batch"
# msgpack of {"type": "set_transform", "path": ..., "matrix": [16 float64]}, as umsgpack.packb writes it.
_TRANSFORM_HEAD = b"\x83\xa4type\xadset_transform\xa4path"
_MATRIX_HEAD = b"\xa6matrix\xdc\x00\x10"
_FLOAT64 = np.dtype([("tag", "u1"), ("value", ">f8")])


def pack_set_transform(path: str, matrix: np.ndarray) -> bytes:
    """The msgpack bytes of meshcat's ``SetTransform(matrix, path)`` command (column-major 4x4, float64)."""
    raw = path.encode("utf-8")
    n = len(raw)
    if n < 32:
        head = bytes([0xA0 | n])
    elif n < 256:
        head = b"\xd9" + bytes([n])
    else:
        head = b"\xda" + n.to_bytes(2, "big")
    values = np.empty(16, dtype=_FLOAT64)
    values["tag"] = 0xCB
    values["value"] = np.asarray(matrix, dtype=float).T.ravel()
    return _TRANSFORM_HEAD + head + raw + _MATRIX_HEAD + values.tobytes()


def _split(path: str) -> tuple[str, ...]:
    return tuple(p for p in path.split("/") if p)


@dataclass
class _Node:
    object: bytes | None = None
    properties: dict[str, bytes] = field(default_factory=dict)
    transform: bytes | None = None


class SceneSink(ABC):
    """Receives meshcat commands (``meshcat.commands.*``) and keeps the scene they build.

    Subclasses implement :meth:`_deliver` (what to do with each packed command besides keeping it).
    """

    def __init__(self) -> None:
        self._nodes: dict[tuple[str, ...], _Node] = {}
        self._animation: bytes | None = None
        self._batch: list[tuple[str, str, bytes]] | None = None
        self.sent = 0
        #: Batches delivered (each one request to a server).
        self.batches = 0

    @contextmanager
    def batch(self) -> Iterator[None]:
        """Deliver the commands sent inside the block together when it ends (see the module docstring).

        A batch inside a batch joins the outer one. The commands are delivered even when the block raises: the
        kept scene already holds them, and the server must show what the sink keeps.
        """
        if self._batch is not None:
            yield
            return
        self._batch = []
        try:
            yield
        finally:
            pending, self._batch = self._batch, None
            if pending:
                self.batches += 1
                self._deliver_batch(pending)

    def _deliver_batch(self, commands: list[tuple[str, str, bytes]]) -> None:
        """Deliver ``(kind, path, packed)`` commands in order (default: one :meth:`_deliver` each)."""
        for kind, path, packed in commands:
            self._deliver(kind, path, packed)

    def send(self, command: Any) -> None:
        """Pack a meshcat command (``meshcat.commands.*``), keep its effect on the scene, and deliver it."""
        umsgpack = require("umsgpack", extra="viz")

        data = command.lower()
        kind = data["type"]
        if kind not in _COMMANDS:
            raise VizError(f"not a meshcat scene command: {kind!r}; valid: {', '.join(_COMMANDS)}")
        self._apply(kind, data["path"], umsgpack.packb(data), data.get("property"))

    def send_transform(self, path: str, matrix: np.ndarray) -> None:
        """``send(SetTransform(matrix, path))`` without the generic msgpack encoder (the same bytes, faster)."""
        self._apply("set_transform", path, pack_set_transform(path, matrix), None)

    def _apply(self, kind: str, path_text: str, packed: bytes, prop: str | None) -> None:
        path = _split(path_text)
        if kind == "delete":
            for key in [k for k in self._nodes if k[: len(path)] == path]:
                del self._nodes[key]
            if not path:
                self._animation = None
        elif kind == "set_animation":
            self._animation = packed
        else:
            node = self._nodes.setdefault(path, _Node())
            if kind == "set_object":
                node.object = packed
                node.properties.clear()
            elif kind == "set_transform":
                node.transform = packed
            else:
                node.properties[str(prop)] = packed
        if self._batch is not None:
            self._batch.append((kind, path_text, packed))
        else:
            self._deliver(kind, path_text, packed)
        self.sent += 1

    @abstractmethod
    def _deliver(self, kind: str, path: str, packed: bytes) -> None:
        """Deliver one packed command (``kind`` is the meshcat command type, ``path`` its scene path)."""

    def scene_commands(self) -> list[bytes]:
        """The packed commands that rebuild the current scene: objects, properties, transforms, then the animation.

        Parents come before children (paths sorted by depth, then by first use), so a page replaying them in order
        ends in the state the live viewer shows.
        """
        order = sorted(enumerate(self._nodes.items()), key=lambda item: (len(item[1][0]), item[0]))
        out: list[bytes] = []
        for _, (_, node) in order:
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties.values())
            if node.transform is not None:
                out.append(node.transform)
        if self._animation is not None:
            out.append(self._animation)
        return out

    @property
    def has_animation(self) -> bool:
        """Whether an animation is set."""
        return self._animation is not None

    def close(self) -> None:  # noqa: B027 - optional hook: most sinks hold nothing
        """Release what the sink holds (nothing for an offline scene)."""


class OfflineScene(SceneSink):
    """A scene kept in memory only: for exporting static pages without a server."""

    def _deliver(self, kind: str, path: str, packed: bytes) -> None:
        return None


class MeshcatScene(SceneSink):
    """A scene forwarded to a meshcat server over ZeroMQ (and kept, for export).

    Args:
        zmq_url: the server's command socket, e.g. ``MeshcatServer().zmq_url`` (``tcp://127.0.0.1:6000``).
        timeout: seconds to wait for the server to acknowledge each command.

    Raises:
        ViewerServerError: the server does not acknowledge a command in time.

    """

    def __init__(self, zmq_url: str, timeout: float = 5.0) -> None:
        super().__init__()
        import zmq

        self.zmq_url = zmq_url
        self._timeout_ms = int(timeout * 1000)
        self._context: Any = zmq.Context.instance()
        self._socket: Any = None
        #: Whether the server takes batched requests (``False`` after a server answered that it does not).
        self.batched = True
        self._connect()

    def _connect(self) -> None:
        import zmq

        if self._socket is not None:
            self._socket.close(linger=0)
        self._socket = self._context.socket(zmq.REQ)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        self._socket.setsockopt(zmq.SNDTIMEO, self._timeout_ms)
        self._socket.connect(self.zmq_url)

    def _request(self, frames: list[bytes]) -> bytes:
        import zmq

        try:
            self._socket.send_multipart(frames)
            return bytes(self._socket.recv())
        except zmq.Again:
            self._connect()  # a REQ socket that missed its reply cannot be used again
            raise ViewerServerError(
                f"the meshcat server at {self.zmq_url} did not answer within {self._timeout_ms} ms"
            ) from None

    def _deliver(self, kind: str, path: str, packed: bytes) -> None:
        reply = self._request([kind.encode(), path.encode(), packed])
        if reply != b"ok":
            raise ViewerServerError(f"the meshcat server at {self.zmq_url} rejected {kind} {path!r}: {reply!r}")

    def _deliver_batch(self, commands: list[tuple[str, str, bytes]]) -> None:
        if not self.batched:
            super()._deliver_batch(commands)
            return
        frames = [BATCH]
        for kind, path, packed in commands:
            frames += [kind.encode(), path.encode(), packed]
        reply = self._request(frames)
        if reply.startswith(b"error: unrecognized"):  # meshcat's own server: one request per command
            self.batched = False
            super()._deliver_batch(commands)
        elif reply != b"ok":
            raise ViewerServerError(f"the meshcat server at {self.zmq_url} rejected a batch: {reply!r}")

    def server_stats(self) -> dict[str, int]:
        """The counters of dexshare's server (:mod:`dexshare.viz.server`): ``batches``, ``dropped`` (for slow tabs)."""
        import json

        reply = self._request([b"dexshare_stats"])
        if reply.startswith(b"error"):
            raise ViewerServerError(f"the meshcat server at {self.zmq_url} keeps no dexshare counters: {reply!r}")
        return {str(k): int(v) for k, v in json.loads(reply).items()}

    def server_static_html(self) -> str:
        """The static page as meshcat's own server builds it (``Visualizer.static_html``), for comparison."""
        return self._request([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        """Close the ZeroMQ socket."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
