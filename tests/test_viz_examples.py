import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_visualize_episode_example_writes_a_page(tmp_path):
    out = tmp_path / "episode.html"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "visualize_episode.py"), str(out), "--frames", "10"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "10 frames at 30 Hz" in proc.stdout
    text = out.read_text()
    assert "MeshCat.Viewer" in text and "synthetic reach-and-grasp" in text
