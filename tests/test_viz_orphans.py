"""A meshcat server dies with the process that started it, whatever kills that process, and leaves no log file.

Real parents (``dexshare viz demo --live`` and ``dexshare teleop``) are started, and killed with SIGTERM or
SIGKILL once their server is up; the server must then exit and its ``dexshare-meshcat-*.log`` be gone.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VIDEO = ROOT.parent / "shared" / "data" / "human_hand_video.mp4"
MODEL = ROOT.parent / "shared" / "models" / "hand_landmarker.task"
VIZ_DEMO = ["viz", "demo", "--live", "--synthetic", "--loops", "0"]
TELEOP = ["teleop", "--source", str(VIDEO), "--model", str(MODEL), "--no-stdin", "--status-every", "0"]


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(c) for c in text]
    return out


def _server_of(parent: subprocess.Popen, timeout: float = 90.0) -> tuple[int, Path]:
    """The pid of the meshcat server ``parent`` started, and its log file (from the server's command line)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert parent.poll() is None, f"the parent exited early ({parent.returncode})"
        for child in _children(parent.pid):
            try:
                argv = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"dexshare.viz.server" in argv and b"--log" in argv:
                return child, Path(os.fsdecode(argv[argv.index(b"--log") + 1]))
        time.sleep(0.2)
    raise AssertionError("no meshcat server started")


def _gone(pid: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state == "Z":  # exited; reaped by init once its parent is gone
            return True
        time.sleep(0.1)
    return False


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc to find the server process")
@pytest.mark.parametrize(
    ("argv", "sig"),
    [(VIZ_DEMO, signal.SIGTERM), (VIZ_DEMO, signal.SIGKILL), (TELEOP, signal.SIGKILL)],
    ids=["viz-demo-SIGTERM", "viz-demo-SIGKILL", "teleop-SIGKILL"],
)
def test_server_dies_with_its_killed_parent(argv, sig, tmp_path):
    if argv is TELEOP:
        if not (VIDEO.exists() and MODEL.exists()):
            pytest.skip(f"needs {VIDEO} and {MODEL}")
        argv = [*argv, "--out", str(tmp_path / "teleop")]
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    parent = subprocess.Popen(
        [sys.executable, "-m", "dexshare.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
        env=env,
        cwd=tmp_path,
    )
    server = None
    try:
        server, log = _server_of(parent)
        assert log.exists()
        parent.send_signal(sig)
        parent.wait(timeout=30)
        assert _gone(server), f"meshcat server {server} outlived its parent ({sig.name})"
        assert not log.exists(), f"{log} was left behind"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if server is not None and not _gone(server, 0.0):
            os.kill(server, signal.SIGKILL)
