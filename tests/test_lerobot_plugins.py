"""dexshare's LeRobot plugins with the real lerobot 0.4.4, real MuJoCo and real MediaPipe on the shared video.

``make test-lerobot`` builds ``.venv-lerobot`` (lerobot, dexshare and the two plugins of ``integrations/lerobot/``)
and runs this module: the three commands of docs/lerobot.md (``lerobot-record`` with the simulated robot and the
hand teleoperator, ``dexshare train``, ``lerobot-record`` with that agent sharing control) with shorter episodes and
fewer training steps, both datasets loaded in lerobot and in dexshare; the devices' checks
(``tests/lerobot_plugin_check.py devices``); a source that stops mid-episode. Skips where the lerobot environment
or ``../shared`` is absent; DEXSHARE_LEROBOT_PYTHON overrides the interpreter.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
from pathlib import Path

import numpy as np
import pytest

from dexshare.datasets.reader import DexshareDataset

ROOT = Path(__file__).resolve().parents[1]
PYTHON = Path(os.environ.get("DEXSHARE_LEROBOT_PYTHON", ROOT / ".venv-lerobot" / "bin" / "python"))
SHARED = ROOT.parent / "shared"
VIDEO = SHARED / "data" / "human_hand_video.mp4"
MODEL = SHARED / "models" / "hand_landmarker.task"
CHECK = ROOT / "tests" / "lerobot_plugin_check.py"
DOC = ROOT / "docs" / "lerobot.md"

pytestmark = pytest.mark.slow


@pytest.fixture(autouse=True)
def _needs() -> None:
    if not PYTHON.exists():
        pytest.skip(f"needs the lerobot environment at {PYTHON} (make test-lerobot creates it)")
    if not (VIDEO.is_file() and MODEL.is_file()):
        pytest.skip(f"needs the shared video and hand model in {SHARED}")


def _env(tmp: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(HF_HOME=str(tmp / "hf"), HF_HUB_OFFLINE="1", MUJOCO_GL=env.get("MUJOCO_GL", "egl"))
    env["PATH"] = f"{PYTHON.parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def _run(args: list[str], tmp: Path, timeout: int = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=tmp, env=_env(tmp), capture_output=True, text=True, timeout=timeout)


def _json(proc: subprocess.CompletedProcess[str]) -> dict:
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def doc_commands() -> list[str]:
    """The commands of docs/lerobot.md's "The three commands" block, continuation lines joined."""
    text = DOC.read_text()
    block = re.search(r"## The three commands.*?```bash\n(.*?)```", text, re.S)
    assert block, "docs/lerobot.md lost its '## The three commands' bash block"
    return [c.strip() for c in block.group(1).replace("\\\n", " ").splitlines() if c.strip()]


def _for_ci(command: str, tmp: Path) -> list[str]:
    """The documented command with CI-sized episodes and training, run from ``tmp`` with the venv's tools."""
    command = command.replace("../shared", str(SHARED)).replace("runs/lerobot", str(tmp / "runs"))
    command = command.replace("--dataset.episode_time_s=10", "--dataset.episode_time_s=1.5")
    command = command.replace("--steps 2000", "--steps 100")
    args = shlex.split(command)
    args[0] = str(PYTHON.parent / args[0])
    return args


def test_the_three_commands_of_the_docs(tmp_path):
    commands = doc_commands()
    assert [shlex.split(c)[:2] for c in commands] == [
        ["lerobot-record", "--robot.type=dexshare_sim"],
        ["dexshare", "train"],
        ["lerobot-record", "--robot.type=dexshare_sim"],
    ]
    runs = [_run(_for_ci(c, tmp_path), tmp_path) for c in commands[:1]]
    assert runs[0].returncode == 0, runs[0].stderr[-4000:]
    train = _run([*_for_ci(commands[1], tmp_path), "--json"], tmp_path)
    fit = _json(train)
    assert fit["episodes"] == 2 and fit["valid_episodes"] == 2 and fit["steps"] == 100
    shared = _run(_for_ci(commands[2], tmp_path), tmp_path)
    assert shared.returncode == 0, shared.stderr[-4000:]
    # The agent shared control in the second recording, at the requested γ (reached through the ramp).
    counts = re.search(r"dexshare_hand: (\d+) actions, (\d+) held, (\d+) shared \(effective gamma up to ([\d.]+)\)",
                       shared.stderr)  # fmt: skip
    assert counts, shared.stderr[-3000:]
    assert int(counts.group(3)) > 0 and float(counts.group(4)) == pytest.approx(0.5)

    for name, repo, episodes in (("human", "local/drawer-human", 2), ("shared", "local/drawer-shared", 1)):
        root = tmp_path / "runs" / name
        lr = _json(_run([str(PYTHON), str(CHECK), "load", str(root), repo], tmp_path))
        assert lr["ok"] and lr["codebase_version"] == "v3.0" and lr["episodes"] == episodes
        assert lr["robot_type"] == "dexshare_sim" and "observation.images.front" in lr["features"]
        assert lr["videos"]["observation.images.front"]["decoded_frames"] == lr["frames"]
        ds = DexshareDataset(root)
        assert ds.num_episodes == episodes and ds.num_frames == lr["frames"]
        assert ds.videos == {"observation.images.front": (72, 96, 3)}
        assert ds.features["observation.state"].shape == (16,) and ds.features["action"].shape == (7,)
        np.testing.assert_allclose(ds.episode(0)["action"][0], lr["action_first"], atol=0)
        assert ds.tasks == ("open the drawer",)


def test_devices_checks_with_real_lerobot(tmp_path):
    out = _json(_run([str(PYTHON), str(CHECK), "devices", str(VIDEO), str(MODEL), str(tmp_path)], tmp_path))
    assert all(v == "ok" for v in out["errors"].values()), out["errors"]
    assert len(out["errors"]) == 10
    assert out["gamma0_bit_for_bit"] and out["frames_compared"] == 45
    assert out["shared_differs"] and out["shared_gamma_max"] == 1.0
    assert out["shared_gamma_largest_step"] <= 0.2 + 1e-9  # gamma_rate 6 /s at 30 Hz: entering never jumps
    assert out["lost_hand_holds"] and out["source_end_holds"]
    assert out["expert_solves_through_robot"] and out["holds_on_success"]
    assert out["reset_time_ignores_actions"] and out["episode_clock"]


def test_a_source_that_stops_mid_episode_keeps_what_was_recorded(tmp_path):
    import cv2

    folder = tmp_path / "camera"
    folder.mkdir()
    cap = cv2.VideoCapture(str(VIDEO))
    for i in range(60):
        ok, bgr = cap.read()
        assert ok
        cv2.imwrite(str(folder / f"{i:04d}.png"), cv2.resize(bgr, (320, 240)))
    cap.release()
    (folder / "0045.png").write_bytes(b"not an image")  # the camera stops delivering at frame 45
    root = tmp_path / "ds"
    proc = _run(
        [str(PYTHON.parent / "lerobot-record"), "--robot.type=dexshare_sim", "--robot.task=gripper_drawer",
         "--teleop.type=dexshare_hand", "--teleop.robot=panda_gripper", f"--teleop.source={folder}",
         f"--teleop.model={MODEL}", "--dataset.repo_id=local/stops", f"--dataset.root={root}",
         "--dataset.single_task=open the drawer", "--dataset.num_episodes=50", "--dataset.episode_time_s=1",
         "--dataset.reset_time_s=0", "--dataset.fps=30", "--dataset.push_to_hub=false", "--play_sounds=false"],
        tmp_path,
    )  # fmt: skip
    assert proc.returncode != 0
    assert "VideoSourceError" in proc.stderr and "0045.png" in proc.stderr, proc.stderr[-3000:]
    ds = DexshareDataset(root)
    # what was recorded before the camera stopped stays, and nothing after it (the episode in progress, if any,
    # is lost: lerobot 0.4.4 gives a device no way to end one)
    assert 1 <= ds.num_episodes < 50 and ds.num_frames <= 45
    lr = _json(_run([str(PYTHON), str(CHECK), "load", str(root), "local/stops"], tmp_path))
    assert lr["episodes"] == ds.num_episodes and lr["frames"] == ds.num_frames
