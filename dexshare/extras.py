"""Optional dependencies: which ``pip install 'dexshare[EXTRA]'`` extra brings each heavy backend.

The base install holds what the robot, hand (keypoints, filters, synthetic hands), retarget, agents and blend
layers import. The other layers import their backend through :func:`require`, which turns a missing module into
a :class:`~dexshare.errors.MissingDependencyError` that names the extra to install:

======================  ==================================================  =========================================
extra                   distributions (import names)                        needed by
======================  ==================================================  =========================================
``vision``              mediapipe, opencv-python-headless (``cv2``)         ``MediaPipeHandEstimator``, video input,
                                                                            the vision calibration
``sim``                 mujoco                                              ``dexshare.sim`` tasks, and the layers
                                                                            that run them (operators, learn, teleop)
``datasets``            pyarrow                                             ``DatasetWriter``, ``DexshareDataset``
``viz``                 meshcat, yourdfpy, trimesh, matplotlib              ``HandView``, ``MeshcatServer``, meshes,
                                                                            ``RobotModel.urdf``, report figures
``hands``               ghand, gymnasium-robotics, orca-arm                 the LEAP, Shadow and OrcaHand models
                                                                            (``robots/*/robot.yaml``, used in place)
``all``                 every extra above
======================  ==================================================  =========================================

:data:`EXTRAS` is the same table as data; ``tests/test_extras.py`` checks it against ``pyproject.toml``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from dexshare.errors import MissingDependencyError, UnknownChoiceError

#: extra -> {import name: distribution that provides it}; the distributions are the extra's in pyproject.toml.
EXTRAS: dict[str, dict[str, str]] = {
    "vision": {"mediapipe": "mediapipe", "cv2": "opencv-python-headless"},
    "sim": {"mujoco": "mujoco"},
    "datasets": {"pyarrow": "pyarrow"},
    "viz": {"meshcat": "meshcat", "yourdfpy": "yourdfpy", "trimesh": "trimesh", "matplotlib": "matplotlib"},
    "hands": {"ghand": "ghand", "gymnasium_robotics": "gymnasium-robotics", "orca_arm": "orca-arm"},
}


def install_hint(extra: str) -> str:
    """The pip command that installs ``extra`` (``pip install 'dexshare[sim]'``)."""
    if extra not in EXTRAS:
        raise UnknownChoiceError("dexshare extra", extra, EXTRAS)
    return f"pip install 'dexshare[{extra}]'"


def require(module: str, *, extra: str) -> ModuleType:
    """Import and return ``module`` (dotted names allowed), which the extra ``extra`` installs.

    Raises:
        MissingDependencyError: ``module`` (or a module it needs) cannot be imported; the message says
            ``pip install 'dexshare[EXTRA]'`` and what the import error was, ``.extra`` is ``extra``.
        UnknownChoiceError: ``extra`` is not one of :data:`EXTRAS` (a programming error).

    """
    hint = install_hint(extra)
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(module, f"{hint} ({exc})", extra=extra) from exc
