"""Building a task's MuJoCo model with MjSpec: a scene file of ``assets/`` plus a robot of the registry.

The robot comes from the same URDF as retargeting (``dexshare.load_robot``). Its root link (the robot's
``wrist_frame``) gets a free joint and is held by a soft weld to a mocap body, ``wrist_target``: the wrist
follows the commanded pose, every robot body is gravity-compensated, and the fingers are driven by position
actuators. Nothing welds or attaches objects: they are moved by contact and friction only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dexshare.errors import SimError

#: Prefix of every robot element in a task model.
ROBOT_PREFIX = "robot/"
#: Name of the mocap body the wrist is welded to.
WRIST_TARGET = "wrist_target"


@dataclass(frozen=True)
class RobotDrive:
    """How a robot is driven in simulation (gains chosen stable at a 2 ms physics step).

    Attributes:
        kp, kv: position-actuator gain [N/m or N m/rad] and damping of every actuated finger joint.
        force: actuator force/torque bound [N or N m].
        damping, armature: joint damping and reflected inertia set on every robot joint (URDF values replaced).
        friction: sliding, torsional, rolling friction of the robot's collision geoms.
        weld_solref: time constant [s] and damping ratio of the wrist weld.

    """

    kp: float
    kv: float
    force: float
    damping: float
    armature: float
    friction: tuple[float, float, float]
    weld_solref: tuple[float, float] = (0.01, 1.0)


HAND_DRIVE = RobotDrive(kp=4.0, kv=0.15, force=3.0, damping=0.05, armature=0.005, friction=(1.5, 0.02, 0.0005))
GRIPPER_DRIVE = RobotDrive(kp=800.0, kv=20.0, force=60.0, damping=1.0, armature=0.05, friction=(1.5, 0.02, 0.0005))


def _robot_spec(urdf_xml: str, keep_visual: bool):
    import mujoco

    tag = (
        '<mujoco><compiler balanceinertia="true" strippath="false" fusestatic="false" '
        f'discardvisual="{"false" if keep_visual else "true"}"/></mujoco>'
    )
    head = urdf_xml.index(">") + 1
    try:
        return mujoco.MjSpec.from_string(urdf_xml[:head] + tag + urdf_xml[head:])
    except ValueError as exc:
        raise SimError(f"MuJoCo cannot load the robot URDF: {exc}") from None


def build_spec(scene_file: Path, robot_name: str):
    """The MjSpec of ``scene_file`` with the robot ``robot_name`` mounted on a mocap-welded floating wrist.

    Returns ``(spec, robot)``: the spec (compile it once), the :class:`~dexshare.robot.model.RobotModel`.
    """
    import mujoco

    from dexshare.robot import load_robot

    robot = load_robot(robot_name)
    if robot.kind not in ("hand", "gripper"):
        raise SimError(f"robot {robot_name!r} is a {robot.kind}; tasks take a floating hand or gripper")
    drive = HAND_DRIVE if robot.kind == "hand" else GRIPPER_DRIVE
    try:
        spec = mujoco.MjSpec.from_file(str(scene_file))
    except ValueError as exc:
        raise SimError(f"MuJoCo cannot load the scene {scene_file}: {exc}") from None
    # The Panda's visual meshes are COLLADA, which MuJoCo does not read: it is drawn with its collision geoms.
    rspec = _robot_spec(robot.urdf_xml, keep_visual=robot.kind == "hand")
    root_name = robot.config.wrist_frame
    if rspec.body(root_name) is None:
        raise SimError(f"robot {robot_name!r}: wrist frame {root_name!r} is not a link of its URDF")
    for joint in rspec.joints:
        joint.damping = np.array([drive.damping, 0.0, 0.0])
        joint.frictionloss = 0.0
        joint.armature = drive.armature
    for geom in rspec.geoms:
        if geom.contype or geom.conaffinity:
            geom.friction = np.array(drive.friction)
            geom.condim = 4
        else:
            geom.group = 2
    frame = spec.worldbody.add_frame()
    spec.attach(rspec, frame=frame, prefix=ROBOT_PREFIX)
    root = spec.body(ROBOT_PREFIX + root_name)
    root.add_freejoint(name=ROBOT_PREFIX + "wrist")
    body = root
    stack = [root]
    while stack:
        body = stack.pop()
        body.gravcomp = 1.0
        stack.extend(body.bodies)
    spec.worldbody.add_body(name=WRIST_TARGET, mocap=True)
    spec.add_equality(
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1=WRIST_TARGET,
        name2=ROBOT_PREFIX + root_name,
        data=np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0], dtype=float),
        solref=np.array(drive.weld_solref),
    )
    for name in robot.joint_names:
        act = spec.add_actuator(name=ROBOT_PREFIX + name, target=ROBOT_PREFIX + name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=drive.kp, kv=drive.kv)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-drive.force, drive.force])
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        i = robot.joint_names.index(name)
        act.ctrlrange = np.array([robot.lower[i], robot.upper[i]])
    # A URDF mimic joint follows its leader through a joint equality (MuJoCo's URDF parser usually adds it).
    coupled = {(e.name1, e.name2) for e in spec.equalities if e.type == mujoco.mjtEq.mjEQ_JOINT}
    for mimic in robot.mimics:
        if (ROBOT_PREFIX + mimic.joint, ROBOT_PREFIX + mimic.leader) in coupled:
            continue
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            name1=ROBOT_PREFIX + mimic.joint,
            name2=ROBOT_PREFIX + mimic.leader,
            data=np.array([mimic.offset, mimic.multiplier, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], dtype=float),
        )
    return spec, robot
