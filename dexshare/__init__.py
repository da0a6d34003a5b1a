"""dexshare: teleoperated demonstration collection with a learned assistant sharing control.

The public API is the handful of names in ``__all__``; heavy backends (pinocchio, torch, mediapipe, mujoco,
meshcat) are imported only when a name that needs them is first used, so ``import dexshare`` stays fast.

Layers, data flowing one way (one sub-package each):

- ``dexshare.robot``: the robot registry (URDF + ``robots/<name>/robot.yaml``).
- ``dexshare.hand``: hand keypoints, estimators, filters.
- ``dexshare.retarget``: keypoints -> robot joints.
- ``dexshare.blend``: shared control (human action + agent -> executed action).
- ``dexshare.agents``: the diffusion assistive agent and baselines.
- ``dexshare.sim``: MuJoCo tasks.
- ``dexshare.learn``: operators, datasets, the joint-learning loop.
- ``dexshare.viz``: meshcat views.
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports
from dexshare.errors import DexshareError

__version__ = "0.1.0"

# name -> module that defines it; resolved on first attribute access (PEP 562).
_LAZY: dict[str, str] = {
    "ActionReplayOperator": "dexshare.operators.base",
    "DatasetWriter": "dexshare.datasets.writer",
    "DexshareDataset": "dexshare.datasets.reader",
    "JointLearning": "dexshare.learn.loop",
    "JointLearningConfig": "dexshare.learn.loop",
    "collect_episodes": "dexshare.learn.loop",
    "run_joint_learning": "dexshare.learn.loop",
    "StudyConfig": "dexshare.experiments.study",
    "run_study": "dexshare.experiments.study",
    "DownstreamConfig": "dexshare.experiments.study",
    "run_downstream": "dexshare.experiments.study",
    "LaggyPilot": "dexshare.operators.base",
    "NoisyPilot": "dexshare.operators.base",
    "Operator": "dexshare.operators.base",
    "OperatorAction": "dexshare.operators.base",
    "dexshare_features": "dexshare.datasets.lerobot_format",
    "SimulatedHuman": "dexshare.operators.human",
    "BCProxyOperator": "dexshare.operators.proxy",
    "ReplayOperator": "dexshare.operators.proxy",
    "RobotConfig": "dexshare.robot",
    "RobotModel": "dexshare.robot.model",
    "list_robots": "dexshare.robot",
    "load_robot": "dexshare.robot",
    "register_robot": "dexshare.robot",
    "Task": "dexshare.sim",
    "list_tasks": "dexshare.sim",
    "HandKeypoints": "dexshare.hand",
    "SyntheticHand": "dexshare.hand.synthetic",
    "load_retargeter": "dexshare.retarget",
    "MediaPipeHandEstimator": "dexshare.hand.mediapipe_estimator",
    "RetargetPipeline": "dexshare.retarget.pipeline",
    "HandView": "dexshare.viz",
    "SceneObject": "dexshare.viz",
    "ViewConfig": "dexshare.viz",
    "render_episode": "dexshare.viz",
    "LiveRatio": "dexshare.teleop",
    "TeleopConfig": "dexshare.teleop",
    "TeleopSession": "dexshare.teleop",
    "Agent": "dexshare.agents",
    "BCAgent": "dexshare.agents",
    "BCRNNAgent": "dexshare.agents",
    "DiffusionAgent": "dexshare.agents",
    "DiffusionConfig": "dexshare.agents",
    "load_agent": "dexshare.agents",
    "AdaptiveRatio": "dexshare.blend",
    "Blender": "dexshare.blend",
    "DiffusionBlender": "dexshare.blend",
    "FixedRatio": "dexshare.blend",
    "IdentityBlender": "dexshare.blend",
    "LinearBlender": "dexshare.blend",
    "ManualRatio": "dexshare.blend",
}

__all__ = ["DexshareError", "__version__", *sorted(_LAZY)]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
