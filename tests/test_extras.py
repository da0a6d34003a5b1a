"""Installable by the layer a rig needs: the extras table, ``require``, and the base layers without the extras.

The subprocess test hides every extra's modules behind a meta-path finder (as in an environment with the base
install only) and runs the base layers for real. The slow test builds a real venv from the lock with the base
install alone (``pip install -c requirements.lock .``).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import tomllib
import venv
from pathlib import Path

import pytest

from dexshare.errors import MissingDependencyError, UnknownChoiceError
from dexshare.extras import EXTRAS, install_hint, require

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
BLOCKED = sorted({module for modules in EXTRAS.values() for module in modules})


def _dist(requirement: str) -> str:
    return re.split(r"[<>=~!;\[ ]", requirement, maxsplit=1)[0].lower()


def test_extras_match_pyproject():
    optional = PYPROJECT["optional-dependencies"]
    for extra, modules in EXTRAS.items():
        assert sorted(_dist(r) for r in optional[extra]) == sorted(modules.values()), extra
    everything = sorted(d for modules in EXTRAS.values() for d in modules.values())
    assert sorted(_dist(r) for r in optional["all"]) == everything
    for extra in EXTRAS:  # same pins in the extra and in "all"
        assert set(optional[extra]) <= set(optional["all"]), extra


def test_base_install_holds_no_extra():
    base = {_dist(r) for r in PYPROJECT["dependencies"]}
    for extra, modules in EXTRAS.items():
        assert not base & set(modules.values()), extra


def test_require_returns_the_module():
    assert require("json", extra="sim").__name__ == "json"


def test_require_names_the_extra():
    with pytest.raises(MissingDependencyError) as info:
        require("dexshare_no_such_backend", extra="sim")
    assert info.value.extra == "sim" and info.value.module == "dexshare_no_such_backend"
    assert "pip install 'dexshare[sim]'" in str(info.value)
    assert isinstance(info.value, ImportError)


def test_unknown_extra_lists_the_extras():
    with pytest.raises(UnknownChoiceError, match="valid choices: datasets, hands, sim, vision, viz"):
        install_hint("physics")


# The base layers with every extra hidden: robot, hand, retarget, agents, blend work; the layers above name
# their extra when asked for it.
BASE_SCRIPT = """
import importlib.abc, sys, tempfile

BLOCKED = set({blocked!r})


class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}} (hidden by the test)", name=name)
        return None


sys.meta_path.insert(0, Block())

import numpy as np

import dexshare
from dexshare.agents import DiffusionAgent, DiffusionConfig
from dexshare.agents.synthetic import smooth_demos
from dexshare.blend import FixedRatio, LinearBlender
from dexshare.errors import MissingDependencyError
from dexshare.hand import HandKeypoints
from dexshare.hand.filters import OneEuroFilter
from dexshare.hand.synthetic import SyntheticHand, pose_q
from dexshare.retarget import load_retargeter

robot = dexshare.load_robot("human_hand")
rt = load_retargeter(robot, "vector")
hand = SyntheticHand()
res = rt.retarget(hand.clean_keypoints(pose_q("power")).positions)
assert np.isfinite(res.q).all() and robot.within_limits(res.q)

s, a, e = smooth_demos(episodes=3, length=40, state_dim=5, action_dim=3, seed=0)
agent = DiffusionAgent(DiffusionConfig(steps=30, hidden=32, batch_size=32))
agent.fit(s, a, e)
act = agent.act(s[0], rng=0)
assert act.shape == (3,) and np.isfinite(act).all()
out = LinearBlender(agent).blend(a[0], s[0], FixedRatio(0.5).gamma, rng=0)
assert out.action.shape == (3,) and np.isfinite(out.action).all()


def extra_of(call):
    try:
        call()
    except MissingDependencyError as exc:
        assert f"dexshare[{{exc.extra}}]" in str(exc), exc
        return exc.extra
    raise AssertionError(f"{{call}} did not raise MissingDependencyError")


import dexshare.sim

found = {{
    "sim": extra_of(lambda: dexshare.sim.make("gripper_pick_place")),
    "vision": extra_of(lambda: dexshare.MediaPipeHandEstimator()),
    "datasets": extra_of(lambda: dexshare.DatasetWriter(tempfile.mkdtemp() + "/ds", fps=10)),
    "viz": extra_of(lambda: dexshare.HandView(robot)),
}}
assert all(k == v for k, v in found.items()), found
leaked = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
assert not leaked, leaked
print("ok")
"""


def test_base_layers_run_without_any_extra(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    code = BASE_SCRIPT.format(blocked=BLOCKED)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300
    )
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]


BASE_LAYERS_CHECK = textwrap.dedent(
    """
    import importlib.util, sys
    import dexshare, dexshare.robot, dexshare.hand, dexshare.retarget, dexshare.agents, dexshare.blend
    from dexshare.errors import MissingDependencyError

    rt = dexshare.load_retargeter("allegro_right")
    missing = [m for m in ("mujoco", "mediapipe", "cv2", "pyarrow") if importlib.util.find_spec(m) is not None]
    assert not missing, f"the base install brought {missing}"
    import dexshare.sim
    try:
        dexshare.make_task("gripper_pick_place")
    except MissingDependencyError as exc:
        assert "dexshare[sim]" in str(exc), exc
    else:
        raise AssertionError("make_task ran without mujoco")
    print("ok", rt.robot.name)
    """
)


@pytest.mark.slow
def test_base_install_in_a_fresh_venv(tmp_path):
    """``pip install -c requirements.lock .`` (no extra) in a new venv imports and runs the base layers.

    Slow: about 130 s on the 2-core machine, most of it installing torch, pinocchio and placo.
    """
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "--quiet", "-c", str(ROOT / "requirements.lock")]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the installed copy, not the checkout
    subprocess.run([*pip, str(ROOT)], check=True, timeout=1200, cwd=tmp_path, env=env)
    out = subprocess.run(
        [str(python), "-c", BASE_LAYERS_CHECK], capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env
    )
    assert out.returncode == 0 and out.stdout.startswith("ok"), out.stderr[-3000:]
