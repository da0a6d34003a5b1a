"""The objects of a MuJoCo task as :class:`~dexshare.viz.SceneObject` records, at their current simulated poses.

Every geom of a body that is neither the world (table, floor), a mocap target nor the robot is drawn as a
primitive: MuJoCo boxes as boxes (full extents), cylinders as cylinders, spheres as spheres. Capsules are
drawn as cylinders of the same radius and total length and listed in ``approximated``; other shapes (meshes,
ellipsoids, planes, height fields) are not drawn and listed in ``skipped``, never silently dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dexshare.viz.config import SceneObject

# mujoco.mjtGeom values (fixed by MuJoCo's C API).
_PLANE, _HFIELD, _SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX = 0, 1, 2, 3, 4, 5, 6


@dataclass(frozen=True)
class TaskObjects:
    """The drawable objects of a task at one instant.

    Attributes:
        objects: one :class:`SceneObject` per drawn geom (named ``<body>.<geom>``).
        approximated: geoms drawn with another shape (capsules as cylinders).
        skipped: geoms of object bodies that cannot be drawn as primitives (name and MuJoCo type).

    """

    objects: tuple[SceneObject, ...]
    approximated: tuple[str, ...] = ()
    skipped: tuple[str, ...] = ()


def _rgb(model: Any, geom: int, avoid_hand_colors: bool) -> tuple[int, float]:
    mat = int(model.geom_matid[geom])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]
    r, g, b, a = (float(np.clip(c, 0.0, 1.0)) for c in rgba)
    if avoid_hand_colors and min(r, g, b) > 0.55 and max(r, g, b) - min(r, g, b) < 0.2:
        r, g, b = 0.5 * r, 0.5 * g, 0.5 * b  # a light grey would read as the white (human-only) hand
    return (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255), max(a, 0.05)


def task_objects(task: Any, *, avoid_hand_colors: bool = True) -> TaskObjects:
    """The objects of ``task`` (a reset :class:`~dexshare.sim.mujoco_task.MujocoTask`) at their current poses.

    With ``avoid_hand_colors`` a light grey object (MuJoCo's fixtures) is drawn at half its brightness, so that
    white in the view can only be the human-only hand.
    """
    tracker = ObjectTracker(task, avoid_hand_colors=avoid_hand_colors)
    return TaskObjects(tracker.now(), tracker.approximated, tracker.skipped)


class ObjectTracker:
    """A task's drawable objects, found once (:func:`task_objects`' rules); :meth:`now` poses them per frame.

    For a live loop: finding the objects reads every geom's name, type, size and colour; posing them reads only
    the tracked geoms' simulated poses. Build it after the task's reset (a reset may change sizes or colours).
    """

    def __init__(self, task: Any, *, avoid_hand_colors: bool = True) -> None:
        self.task = task
        model, data = task.model, task.data
        self._geoms: list[tuple[int, SceneObject]] = []
        approximated: list[str] = []
        skipped: list[str] = []
        for geom in range(model.ngeom):
            body = int(model.geom_bodyid[geom])
            if body == 0 or int(model.body_mocapid[body]) >= 0 or task._is_robot(geom):
                continue
            if float(model.geom_rgba[geom][3]) == 0.0 and int(model.geom_matid[geom]) < 0:
                continue  # invisible helper geom
            gtype = int(model.geom_type[geom])
            bname = model.body(body).name or f"body{body}"
            gname = model.geom(geom).name or f"geom{geom}"
            name = gname if gname.startswith(bname) else f"{bname}.{gname}"
            name = "".join(c if c.isalnum() or c in "_-." else "_" for c in name)
            size = np.asarray(model.geom_size[geom], dtype=float)
            T = _pose(data, geom)
            color, alpha = _rgb(model, geom, avoid_hand_colors)
            if gtype == _BOX:
                obj = SceneObject(name, "box", tuple(2.0 * size[:3]), T, color, alpha)
            elif gtype == _CYLINDER:
                obj = SceneObject(name, "cylinder", (size[0], 2.0 * size[1]), T, color, alpha)
            elif gtype == _SPHERE:
                obj = SceneObject(name, "sphere", (size[0],), T, color, alpha)
            elif gtype == _CAPSULE:
                obj = SceneObject(name, "cylinder", (size[0], 2.0 * (size[1] + size[0])), T, color, alpha)
                approximated.append(name)
            else:
                skipped.append(f"{name} (mjtGeom {gtype})")
                continue
            self._geoms.append((geom, obj))
        #: Geoms drawn with another shape (capsules as cylinders).
        self.approximated = tuple(approximated)
        #: Geoms of object bodies that cannot be drawn as primitives (name and MuJoCo type).
        self.skipped = tuple(skipped)

    def now(self) -> tuple[SceneObject, ...]:
        """The objects at the task's current simulated poses."""
        data = self.task.data
        return tuple(obj.at(_pose(data, g)) for g, obj in self._geoms)


def _pose(data: Any, geom: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(data.geom_xmat[geom], dtype=float).reshape(3, 3)
    T[:3, 3] = np.asarray(data.geom_xpos[geom], dtype=float)
    return T
