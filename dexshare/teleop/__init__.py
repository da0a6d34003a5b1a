"""Live teleoperation: a camera or a video -> estimator -> retarget -> blend -> MuJoCo -> meshcat -> dataset.

``TeleopSession(source, robot, task, blender, ratio, agent=None, view=None, recorder=None).run()`` is the loop;
``LiveRatio`` + ``StdinCommands`` change γ while it runs. ``dexshare teleop`` is the command line around it.
``HandActionStream`` is the loop's front half for a device driver (the LeRobot teleoperator, docs/lerobot.md).
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "FRONT_CAMERA": "dexshare.teleop.session",
    "HandActionStream": "dexshare.teleop.stream",
    "SimLink": "dexshare.teleop.link",
    "StreamConfig": "dexshare.teleop.stream",
    "StreamStep": "dexshare.teleop.stream",
    "CommandResult": "dexshare.teleop.control",
    "LiveRatio": "dexshare.teleop.control",
    "StdinCommands": "dexshare.teleop.control",
    "TeleopConfig": "dexshare.teleop.session",
    "TeleopResult": "dexshare.teleop.session",
    "TeleopSession": "dexshare.teleop.session",
    "TeleopStep": "dexshare.teleop.session",
    "AsyncView": "dexshare.teleop.viewer",
    "make_teleop_task": "dexshare.teleop.session",
    "physics_dt_for": "dexshare.teleop.session",
    "teleop_features": "dexshare.teleop.session",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
