"""Operators, LeRobot v3.0 datasets and (later) the joint-learning loop.

Names are resolved on first use so that importing this package stays light (pyarrow is imported only by
the dataset code when it runs).
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "ActionReplayOperator": "dexshare.learn.operators",
    "BCProxyOperator": "dexshare.learn.proxy",
    "ReplayOperator": "dexshare.learn.proxy",
    "SimulatedHuman": "dexshare.learn.human",
    "SkillLevel": "dexshare.learn.human",
    "calibrated_noise": "dexshare.learn.calibration",
    "DatasetWriter": "dexshare.learn.dataset",
    "DexshareDataset": "dexshare.learn.dataset",
    "EpisodeInfo": "dexshare.learn.dataset",
    "Feature": "dexshare.learn.lerobot_format",
    "LaggyPilot": "dexshare.learn.operators",
    "NoisyPilot": "dexshare.learn.operators",
    "Operator": "dexshare.learn.operators",
    "OperatorAction": "dexshare.learn.operators",
    "OperatorWrapper": "dexshare.learn.operators",
    "dexshare_features": "dexshare.learn.lerobot_format",
    "list_operators": "dexshare.learn.operators",
    "make_operator": "dexshare.learn.operators",
    "register_operator": "dexshare.learn.operators",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
