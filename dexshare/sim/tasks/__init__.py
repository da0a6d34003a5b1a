"""The six built-in tasks, one module each (scene files in ``assets/tasks/``)."""

from __future__ import annotations

from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.tasks.gripper_drawer import GripperDrawer
from dexshare.sim.tasks.gripper_pick_place import GripperPickPlace
from dexshare.sim.tasks.gripper_push_cube import GripperPushCube
from dexshare.sim.tasks.hand_door import HandDoor
from dexshare.sim.tasks.hand_hammer import HandHammer
from dexshare.sim.tasks.hand_pick_place import HandPickPlace

BUILTIN_TASKS: tuple[type[MujocoTask], ...] = (
    GripperPickPlace,
    GripperDrawer,
    GripperPushCube,
    HandPickPlace,
    HandDoor,
    HandHammer,
)
