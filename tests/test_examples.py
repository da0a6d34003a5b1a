"""Smoke tests of examples/custom_rig.py and examples/shared_control_sim.py: they run and report what they did."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600, check=False, cwd=ROOT)


def test_custom_rig_example_on_the_shared_video(hand_video_file, hand_model_file):
    proc = _run("examples/custom_rig.py", "--source", str(hand_video_file), "--model", str(hand_model_file),
                "--frames", "45")  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    pattern = r"human alone: (\d+) frames \((\d+) with a hand, (\d+) held\), wrist moved ([\d.]+) m"
    human = re.search(pattern, proc.stdout)
    assert human, proc.stdout
    frames, detected, held, moved = int(human[1]), int(human[2]), int(human[3]), float(human[4])
    assert frames == 45 and detected + held == 45 and detected >= 40 and moved > 0.0
    fit = re.search(r"BC agent: 300 steps .* loss ([\d.]+) -> ([\d.]+)", proc.stdout)
    assert fit and float(fit[2]) < float(fit[1]), proc.stdout  # the agent learnt from the rig's log
    assert "shared (gamma 0.3): final wrist" in proc.stdout


def test_shared_control_sim_example_writes_a_page(tmp_path):
    page = tmp_path / "episode.html"
    proc = _run("examples/shared_control_sim.py", "--steps", "30", "--demos", "2", "--train-steps", "120", "--html",
                str(page))  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert re.search(r"DiffusionAgent \(K = 50\) trained for 120 steps", proc.stdout), proc.stdout
    run = re.search(r"hand_pick_place: (\d+) steps, success=(True|False), mean effective gamma ([\d.]+)", proc.stdout)
    assert run and int(run[1]) == 30 and abs(float(run[3]) - 0.3) < 1e-9, proc.stdout
    text = page.read_text()
    assert "MeshCat.Viewer" in text and "diffusion-blended" in text
