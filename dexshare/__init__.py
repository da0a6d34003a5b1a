"""dexshare: teleoperated demonstration collection with a learned assistant sharing control.

The public API is the handful of names in ``__all__``, one or a few per layer; everything else is imported from
its layer package (``from dexshare.blend import ManualRatio``). Heavy backends (pinocchio, torch, mediapipe,
mujoco, meshcat) are imported only when a name that needs them is first used, so ``import dexshare`` stays fast.

Layers, data flowing one way (one sub-package each; ``pip install 'dexshare[EXTRA]'`` where a layer needs an
extra, see :mod:`dexshare.extras`):

- ``dexshare.robot``: the robot registry (URDF + ``robots/<name>/robot.yaml``).
- ``dexshare.hand``: hand keypoints, estimators (MediaPipe: ``[vision]``), filters, the vision calibration.
- ``dexshare.retarget``: keypoints -> robot joints.
- ``dexshare.agents``: the diffusion assistive agent and baselines.
- ``dexshare.blend``: shared control (human action + agent -> executed action) and control ratios.
- ``dexshare.sim``: MuJoCo tasks (``[sim]``).
- ``dexshare.datasets``: the LeRobot v3.0 writer and reader (``[datasets]``).
- ``dexshare.operators``: simulated and replayed operators, one registry.
- ``dexshare.learn``: collection and the joint-learning loop (Algorithm 1).
- ``dexshare.experiments``: the study, downstream comparison and reports.
- ``dexshare.viz``: meshcat views (``[viz]``).
- ``dexshare.teleop``: the live teleoperation loop.
- ``dexshare.errors``: the exception tree, one base per layer under :class:`DexshareError`.
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports
from dexshare.errors import DexshareError

__version__ = "0.1.0"

# public name -> module that defines it ("module:attribute" where the names differ); resolved on first
# attribute access (PEP 562). Grouped by layer, lowest first.
_LAZY: dict[str, str] = {
    "load_robot": "dexshare.robot",
    "HandKeypoints": "dexshare.hand",
    "MediaPipeHandEstimator": "dexshare.hand",
    "load_retargeter": "dexshare.retarget",
    "RetargetPipeline": "dexshare.retarget",
    "DiffusionAgent": "dexshare.agents",
    "load_agent": "dexshare.agents",
    "AdaptiveRatio": "dexshare.blend",
    "DiffusionBlender": "dexshare.blend",
    "FixedRatio": "dexshare.blend",
    "LinearBlender": "dexshare.blend",
    "list_tasks": "dexshare.sim",
    "make_task": "dexshare.sim:make",
    "DatasetWriter": "dexshare.datasets",
    "DexshareDataset": "dexshare.datasets",
    "SimulatedHuman": "dexshare.operators",
    "make_operator": "dexshare.operators",
    "collect_episodes": "dexshare.learn",
    "JointLearning": "dexshare.learn",
    "JointLearningConfig": "dexshare.learn",
    "HandView": "dexshare.viz",
    "TeleopSession": "dexshare.teleop",
}

__all__ = ["DexshareError", "__version__", *sorted(_LAZY)]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
