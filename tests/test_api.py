"""The public surface: a short ``__all__`` whose names all resolve, and an ``import dexshare`` that stays light."""

import importlib
import subprocess
import sys

import pytest

import dexshare

# Names that were top-level exports once and now live only in their layer package (or module).
LAYER_NAMES = {
    "ActionReplayOperator": "dexshare.operators",
    "Agent": "dexshare.agents",
    "BCAgent": "dexshare.agents",
    "BCProxyOperator": "dexshare.operators",
    "BCRNNAgent": "dexshare.agents",
    "Blender": "dexshare.blend",
    "DiffusionConfig": "dexshare.agents",
    "DownstreamConfig": "dexshare.experiments",
    "IdentityBlender": "dexshare.blend",
    "LaggyPilot": "dexshare.operators",
    "LiveRatio": "dexshare.teleop",
    "ManualRatio": "dexshare.blend",
    "NoisyPilot": "dexshare.operators",
    "Operator": "dexshare.operators",
    "OperatorAction": "dexshare.operators",
    "ReplayOperator": "dexshare.operators",
    "RobotConfig": "dexshare.robot",
    "RobotModel": "dexshare.robot.model",
    "SceneObject": "dexshare.viz",
    "StudyConfig": "dexshare.experiments",
    "SyntheticHand": "dexshare.hand.synthetic",
    "Task": "dexshare.sim",
    "TeleopConfig": "dexshare.teleop",
    "ViewConfig": "dexshare.viz",
    "dexshare_features": "dexshare.datasets",
    "list_robots": "dexshare.robot",
    "register_robot": "dexshare.robot",
    "render_episode": "dexshare.viz",
    "run_downstream": "dexshare.experiments",
    "run_joint_learning": "dexshare.learn",
    "run_study": "dexshare.experiments",
}


def test_all_names_exist():
    for name in dexshare.__all__:
        assert getattr(dexshare, name) is not None, name


def test_public_surface_fits_on_one_screen():
    assert len(dexshare.__all__) <= 25, len(dexshare.__all__)


def test_all_is_unique():
    assert len(set(dexshare.__all__)) == len(dexshare.__all__)


def test_make_task_is_the_sim_registry():
    import dexshare.sim

    assert dexshare.make_task is dexshare.sim.make
    assert "make_task" in dir(dexshare)


@pytest.mark.parametrize(("name", "module"), sorted(LAYER_NAMES.items()))
def test_former_exports_live_in_their_layer(name, module):
    assert name not in dexshare.__all__
    assert getattr(importlib.import_module(module), name) is not None


def test_unknown_attribute_raises_attribute_error():
    with pytest.raises(AttributeError, match="does_not_exist"):
        dexshare.does_not_exist  # noqa: B018


def test_import_is_light():
    heavy = ["torch", "mediapipe", "mujoco", "meshcat", "pinocchio", "placo", "cv2", "yourdfpy", "pyarrow"]
    code = f"import sys, dexshare; print(','.join(m for m in {heavy!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"import dexshare pulled in heavy modules: {out}"
