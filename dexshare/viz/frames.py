"""The frames a :class:`~dexshare.viz.view.HandView` shows, and the keypoint-skeleton geometry it draws."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidViewInputError
from dexshare.viz.config import HAND_BONES, SceneObject, ViewConfig

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

COLUMNS = ("human", "shared")
_EYE_DIRECTION = np.array([1.0, 0.0, 0.35]) / np.linalg.norm([1.0, 0.0, 0.35])


@dataclass(frozen=True, eq=False)
class ViewFrame:
    """One frame as a :class:`HandView` draws it (the arguments of :meth:`HandView.update`).

    Attributes:
        q_human: (nq,) joints of the human-only retargeted action [rad], or ``None`` (white hand hidden).
        q_shared: (nq,) joints of the shared-control action [rad], or ``None`` (cyan hand hidden).
        keypoints: (21, 3) human keypoints in the canonical wrist frame [m], or ``None`` (skeleton hidden).
        T_world_wrist: (4, 4) pose of the robot's wrist frame for the human-only action; ``None`` is the identity.
        T_world_wrist_shared: the same for the shared-control action; ``None`` uses ``T_world_wrist``.
        objects: the task's objects at this frame.

    """

    q_human: Any = None
    q_shared: Any = None
    keypoints: Any = None
    T_world_wrist: Any = None
    T_world_wrist_shared: Any = None
    objects: tuple[SceneObject, ...] = ()


@dataclass(frozen=True)
class ViewUpdate:
    """What one :meth:`HandView.update` did.

    Attributes:
        commands: meshcat commands sent (transforms that changed, visibility switches, new objects).
        hidden: parts not drawn in this frame because their input was ``None`` (``human``, ``shared``,
            ``skeleton``).
        info: ``out_of_limits`` (hands whose q is outside the joint limits: drawn as given, not clipped),
            ``stale_objects`` (objects drawn earlier but absent from this update: left at their last pose).

    """

    commands: int
    hidden: tuple[str, ...]
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Recording:
    """A recorded animation (the meshcat timeline of an episode), as set in the view's scene.

    Attributes:
        n_frames: frames recorded.
        fps: playback rate [Hz].
        duration_s: ``(n_frames - 1) / fps``.
        animated_paths: scene paths with a track.
        info: ``out_of_limits_frames`` (per hand, frames whose q is outside the limits: drawn as given),
            ``hidden_frames`` (per part, frames where its input was missing: hidden in those frames).

    """

    n_frames: int
    fps: float
    duration_s: float
    animated_paths: int
    info: dict[str, Any] = field(default_factory=dict)


def _pose(value: Any, what: str) -> np.ndarray:
    if value is None:
        return np.eye(4)
    T = np.asarray(value, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidViewInputError(what, value, "a finite 4x4 homogeneous transform [m]")
    return T


def _keypoints(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    kp = np.asarray(value, dtype=float)
    if kp.shape != (21, 3):
        raise InvalidViewInputError("keypoints", value, "(21, 3) MediaPipe keypoints [m] in the canonical wrist frame")
    if not np.all(np.isfinite(kp)):
        raise InvalidViewInputError("keypoints", value, "finite values (pass None when the hand is not detected)")
    return kp


def _objects(value: Iterable[SceneObject] | Mapping[str, SceneObject] | None) -> tuple[SceneObject, ...]:
    if value is None:
        return ()
    if isinstance(value, Mapping):
        for key, obj in value.items():
            if not isinstance(obj, SceneObject) or obj.name != key:
                raise InvalidViewInputError(f"objects[{key!r}]", obj, f"a SceneObject named {key!r}")
        items = tuple(value.values())
    else:
        items = tuple(value)
    for obj in items:
        if not isinstance(obj, SceneObject):
            raise InvalidViewInputError("objects", obj, "SceneObject records (name, shape, size, pose, colour)")
    names = [o.name for o in items]
    if len(set(names)) != len(names):
        raise InvalidViewInputError("objects", names, "objects with unique names")
    return items


def _bone_transform(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose and scale of a unit cylinder (axis +y, meshcat/three.js) spanning ``a`` to ``b``."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (a + b)
    if length < 1e-9:
        return T, np.array([1.0, 1e-9, 1.0])
    y = d / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    T[:3, :3] = np.column_stack([x, y, z])
    return T, np.array([1.0, length, 1.0])


def _skeleton_template(config: ViewConfig) -> dict[str, np.ndarray]:
    """Unit shapes of the live skeleton mesh: a sphere per keypoint, an 8-sided tube per bone."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=1, radius=config.keypoint_radius)
    angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * config.bone_radius  # (8, 2)
    k = np.arange(8)
    tube = np.concatenate([np.stack([k, (k + 1) % 8, 8 + k], 1), np.stack([(k + 1) % 8, 8 + (k + 1) % 8, 8 + k], 1)])
    rgb = [np.array([(c >> 16) & 255, (c >> 8) & 255, c & 255]) / 255.0 for c in (config.keypoint_color,
                                                                              config.bone_color)]  # fmt: skip
    return {
        "sphere_v": np.asarray(sphere.vertices, dtype=float),
        "sphere_f": np.asarray(sphere.faces, dtype=np.int64),
        "ring": ring,
        "tube_f": tube,
        "kp_rgb": rgb[0],
        "bone_rgb": rgb[1],
    }


def _skeleton_mesh(tpl: dict[str, np.ndarray], pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (V, 3), faces (F, 3) and vertex colours (V, 3) of the skeleton through keypoints ``pts`` (21, 3)."""
    sv, sf = tpl["sphere_v"], tpl["sphere_f"]
    spheres_v = (pts[:, None, :] + sv[None]).reshape(-1, 3)
    spheres_f = (sf[None] + (np.arange(len(pts)) * len(sv))[:, None, None]).reshape(-1, 3)
    bones = np.array(HAND_BONES)
    a, b = pts[bones[:, 0]], pts[bones[:, 1]]
    d = b - a
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    helper = np.where(np.abs(d[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
    u = np.cross(d, helper)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    v = np.cross(d, u)
    ring = tpl["ring"]
    offs = ring[None, :, :1] * u[:, None, :] + ring[None, :, 1:] * v[:, None, :]  # (B, 8, 3)
    tubes_v = np.concatenate([a[:, None] + offs, b[:, None] + offs], axis=1).reshape(-1, 3)  # (B*16, 3)
    base = len(spheres_v)
    tubes_f = (tpl["tube_f"][None] + (base + np.arange(len(bones)) * 16)[:, None, None]).reshape(-1, 3)
    colors = np.concatenate(
        [np.broadcast_to(tpl["kp_rgb"], spheres_v.shape), np.broadcast_to(tpl["bone_rgb"], tubes_v.shape)]
    )
    return np.concatenate([spheres_v, tubes_v]), np.concatenate([spheres_f, tubes_f]), colors


def palm_facing_wrist_pose(robot: RobotModel) -> np.ndarray:
    """``T_world_wrist`` (4, 4) that turns a hand palm-on to the default camera, its fingers up.

    The hand's human canonical frame (``R_palm_human`` in its palm frame) is laid along the world axes: +x (the
    palm normal) towards the default eye, +z along the fingers. Robots that are not hands: the identity.
    """
    if robot.kind != "hand":
        return np.eye(4)
    q0 = robot.neutral()
    poses = robot.fk(q0, [robot.config.palm_frame, robot.config.wrist_frame])
    R_root_human = poses[robot.config.palm_frame][:3, :3] @ robot.R_palm_human
    T_world_root = np.eye(4)
    T_world_root[:3, :3] = R_root_human.T
    return T_world_root @ poses[robot.config.wrist_frame]
