"""The robot registry: ``robots/<name>/robot.yaml`` files, loaded into :class:`RobotModel`.

Built-in robots are the folders of ``robots/`` that hold a ``robot.yaml``. Users add their own with
:func:`register_robot` or load one directly with ``load_robot("path/to/robot.yaml")``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from dexshare.config import load_yaml
from dexshare.errors import UnknownRobotError
from dexshare.paths import robots_dir
from dexshare.registry import Registry
from dexshare.robot.config import FINGERS, KEYPOINT_NAMES, RobotConfig, UrdfSource

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

__all__ = [
    "FINGERS",
    "KEYPOINT_NAMES",
    "RobotConfig",
    "UrdfSource",
    "list_robots",
    "load_robot",
    "load_robot_config",
    "register_robot",
]


def _builtin_robots(registry: Registry[Path]) -> None:
    for yaml_path in sorted(robots_dir().glob("*/robot.yaml")):
        registry.register(yaml_path.parent.name, yaml_path)


_REGISTRY: Registry[Path] = Registry("robot", UnknownRobotError, _builtin_robots)


def register_robot(path: str | Path) -> RobotConfig:
    """Register the robot described by the YAML file ``path`` under the ``name`` it declares."""
    path = Path(path).resolve()
    config = load_yaml(RobotConfig, path)
    _REGISTRY.register(config.name, path)
    return config


def list_robots() -> list[str]:
    """Names of the registered robots."""
    return _REGISTRY.names()


def _config_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or Path(text).is_file():
        return Path(text).resolve()
    return _REGISTRY.get(text)


def load_robot_config(name_or_path: str | Path) -> RobotConfig:
    """The validated :class:`RobotConfig` of a registered robot name or a ``robot.yaml`` path."""
    return load_yaml(RobotConfig, _config_path(name_or_path))


def load_robot(name_or_path: str | Path) -> RobotModel:
    """Load a robot by registered name (``allegro_right``...) or from a ``robot.yaml`` path.

    Raises:
        UnknownRobotError: the name is not registered (the message lists the registered robots).
        ConfigError: the YAML has a missing, unknown or invalid field.
        UrdfNotFoundError: the URDF the config names does not exist.
        FrameNotFoundError / JointNotFoundError: the config names a frame or joint the URDF lacks.

    """
    from dexshare.robot.model import RobotModel

    path = _config_path(name_or_path)
    return RobotModel(load_yaml(RobotConfig, path), path.parent)
