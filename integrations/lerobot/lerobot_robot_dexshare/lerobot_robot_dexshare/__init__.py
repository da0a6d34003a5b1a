"""dexshare's six MuJoCo tasks as a LeRobot ``Robot``: ``--robot.type=dexshare_sim`` (docs/lerobot.md)."""

from lerobot_robot_dexshare.config_dexshare_sim import DexshareSimConfig
from lerobot_robot_dexshare.dexshare_sim import DexshareSim

__all__ = ["DexshareSim", "DexshareSimConfig"]
