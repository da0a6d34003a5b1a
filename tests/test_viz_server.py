"""The live path: a real meshcat server on 127.0.0.1 only, a HandView drawing on it, a websocket client receiving."""

from __future__ import annotations

import os
import signal
import socket
import urllib.request

import numpy as np
import pytest

import dexshare
from dexshare.errors import ViewerServerError
from dexshare.viz import HandView, MeshcatServer
from dexshare.viz.live import WebsocketCounter, play
from dexshare.viz.scene import MeshcatScene


@pytest.fixture(scope="module")
def server():
    with MeshcatServer() as s:
        yield s


def _listening(pid: int) -> list[tuple[str, int]]:
    """(address, port) of the TCP sockets process ``pid`` listens on, from /proc (IPv4 and IPv6)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        if not os.path.exists(table):
            continue
        with open(table) as f:
            next(f)
            for line in f:
                cols = line.split()
                local, state, inode = cols[1], cols[3], cols[9]
                if state != "0A" or inode not in inodes:  # 0A = LISTEN
                    continue
                addr_hex, port_hex = local.split(":")
                if width == 8:
                    addr = socket.inet_ntop(socket.AF_INET, bytes.fromhex(addr_hex)[::-1])
                else:
                    raw = b"".join(bytes.fromhex(addr_hex[i : i + 8])[::-1] for i in range(0, 32, 8))
                    addr = socket.inet_ntop(socket.AF_INET6, raw)
                out.append((addr, int(port_hex, 16)))
    return out


def test_server_listens_on_loopback_only(server):
    listening = _listening(server.pid)
    web_port = int(server.web_url.split(":")[2].split("/")[0])
    zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
    ports = {p for _, p in listening}
    assert {web_port, zmq_port} <= ports, listening
    assert all(addr == "127.0.0.1" for addr, _ in listening), listening
    assert server.web_url.startswith("http://127.0.0.1:") and server.zmq_url.startswith("tcp://127.0.0.1:")
    with urllib.request.urlopen(server.web_url, timeout=10) as response:  # the viewer page itself
        assert response.status == 200 and b"main.min.js" in response.read()


def test_live_view_reaches_a_connected_client(server):
    robot = dexshare.load_robot("allegro_right")
    client = WebsocketCounter(server.web_url)
    try:
        view = HandView(robot, server=server)
        assert view.web_url == server.web_url
        rng = np.random.default_rng(0)
        for _ in range(5):
            view.update(q_human=robot.random_q(rng), q_shared=robot.random_q(rng))
        assert client.wait_for(view.sink.sent, timeout=20), (client.received, view.sink.sent)
        # meshcat's own static page (the server's scene) has every object the view sent
        page = view.sink.server_static_html()
        assert "MeshCat.Viewer" in page and page.count("fetch(") >= 2 * len(view.meshes)
        view.close()
    finally:
        client.close()


def test_play_paces_frames(server):
    robot = dexshare.load_robot("allegro_right")
    frames = list(dexshare.viz.synthetic_grasp_episode(robot, n_frames=10).frames)
    with HandView(robot, server=server) as view:
        rate = play(view, frames, fps=20)
    # paced: never faster than asked; the lower bound only says it plays (a loaded 2-core machine is slow)
    assert 3 < rate <= 21


def test_cli_viz_demo_live_plays_on_a_loopback_server():
    import json

    from click.testing import CliRunner

    from dexshare.cli import main

    result = CliRunner().invoke(main, ["viz", "demo", "--live", "--frames", "10", "--loops", "1", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.output.strip().splitlines()[-1])
    assert row["web_url"].startswith("http://127.0.0.1:") and row["loops"] == 1
    assert row["achieved_hz"] > 3  # it plays; a loaded 2-core machine is slow


def test_dead_server_is_a_clear_error():
    robot = dexshare.load_robot("allegro_right")
    s = MeshcatServer()
    view = HandView(robot, sink=MeshcatScene(s.zmq_url, timeout=0.5))
    os.kill(s.pid, signal.SIGKILL)
    s.process.wait()
    with pytest.raises(ViewerServerError, match="did not answer"):
        view.update(q_human=robot.upper, q_shared=robot.lower)
    s.close()
    assert not s.running
