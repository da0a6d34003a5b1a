"""dexshare's hand-tracking teleoperator for LeRobot: ``--teleop.type=dexshare_hand`` (docs/lerobot.md)."""

from lerobot_teleoperator_dexshare.config_dexshare_hand import DexshareHandConfig
from lerobot_teleoperator_dexshare.dexshare_hand import DexshareAction, DexshareHand

__all__ = ["DexshareAction", "DexshareHand", "DexshareHandConfig"]
