"""Configs and records of the viz layer: :class:`ViewConfig` (how a view looks) and :class:`SceneObject`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from dexshare.errors import InvalidFieldError

#: The human-only retargeted hand (white, lit) and the shared-control hand (cyan): the method's figure colours.
HUMAN_COLOR = 0xF2F2F2
SHARED_COLOR = 0x00FFFF
LAYOUTS = ("side_by_side", "overlay")
SHAPES = ("box", "cylinder", "sphere")
#: The 20 bones of the MediaPipe hand skeleton, as (parent, child) keypoint indices.
HAND_BONES: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 2), (2, 3), (3, 4),
    (0, 5), (5, 6), (6, 7), (7, 8),
    (0, 9), (9, 10), (10, 11), (11, 12),
    (0, 13), (13, 14), (14, 15), (15, 16),
    (0, 17), (17, 18), (18, 19), (19, 20),
)  # fmt: skip


def _check_color(field: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 0xFFFFFF:
        raise InvalidFieldError(field, value, "an RGB colour 0xRRGGBB as an integer in 0..0xFFFFFF")


def _check_rgb(field: str, value: tuple[float, float, float]) -> None:
    if len(value) != 3 or not all(isinstance(c, (int, float)) and 0.0 <= c <= 1.0 for c in value):
        raise InvalidFieldError(field, value, "three numbers in [0, 1] (r, g, b)")


@dataclass(frozen=True)
class ViewConfig:
    """How a :class:`~dexshare.viz.HandView` draws its scene.

    Attributes:
        layout: ``side_by_side`` (the human-only hand on the left, the shared-control hand on the right, as seen
            by the default camera) or ``overlay`` (both in the same world, the human-only hand see-through).
        spacing: distance [m] between the two columns of ``side_by_side``; ``None`` picks it from the hand's size.
        human_color, shared_color: mesh colours, 0xRRGGBB.
        human_opacity: opacity of the human-only hand (1 opaque); ``overlay`` usually wants about 0.5.
        keypoint_color, bone_color: the human keypoint skeleton's spheres and bones.
        keypoint_radius, bone_radius: their sizes [m].
        background_top, background_bottom: the viewer's background gradient (r, g, b in [0, 1]); not white, so
            that white pixels of a screenshot can only be the human-only hand.
        show_grid: whether meshcat's ground grid is drawn.
        camera_distance: distance [m] of the default camera from the hands; ``None`` picks it from their size.
        fps: frame rate [Hz] of recorded animations.

    """

    layout: Literal["side_by_side", "overlay"] = "side_by_side"
    spacing: float | None = None
    human_color: int = HUMAN_COLOR
    shared_color: int = SHARED_COLOR
    human_opacity: float = 1.0
    keypoint_color: int = 0xFF8C1A
    bone_color: int = 0xFFC04D
    keypoint_radius: float = 0.006
    bone_radius: float = 0.0025
    background_top: tuple[float, float, float] = (0.16, 0.18, 0.22)
    background_bottom: tuple[float, float, float] = (0.30, 0.32, 0.36)
    show_grid: bool = False
    camera_distance: float | None = None
    fps: float = 30.0

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise InvalidFieldError("layout", self.layout, "one of " + ", ".join(LAYOUTS))
        if self.spacing is not None and not self.spacing > 0:
            raise InvalidFieldError("spacing", self.spacing, "a positive distance [m] or None (automatic)")
        for name in ("human_color", "shared_color", "keypoint_color", "bone_color"):
            _check_color(name, getattr(self, name))
        if not 0.0 < self.human_opacity <= 1.0:
            raise InvalidFieldError("human_opacity", self.human_opacity, "a number in (0, 1]")
        for name in ("keypoint_radius", "bone_radius"):
            if not getattr(self, name) > 0:
                raise InvalidFieldError(name, getattr(self, name), "a positive size [m]")
        _check_rgb("background_top", self.background_top)
        _check_rgb("background_bottom", self.background_bottom)
        if self.camera_distance is not None and not self.camera_distance > 0:
            raise InvalidFieldError("camera_distance", self.camera_distance, "a positive distance [m] or None")
        if not 0 < self.fps <= 1000:
            raise InvalidFieldError("fps", self.fps, "a frame rate in (0, 1000] Hz")


@dataclass(frozen=True, eq=False)
class SceneObject:
    """A task object drawn as a primitive: the record a simulated task hands to the view.

    Attributes:
        name: unique within a scene (letters, digits, ``_-.``).
        shape: ``box``, ``cylinder`` (axis along its local z) or ``sphere``.
        size: box: full extents (x, y, z) [m]; cylinder: (radius, height) [m]; sphere: (radius,) [m].
        T_world_object: (4, 4) pose of the object's centre in the world [m].
        color: 0xRRGGBB.
        opacity: in (0, 1].

    """

    name: str
    shape: Literal["box", "cylinder", "sphere"]
    size: tuple[float, ...]
    T_world_object: Any = None
    color: int = 0xD9822B
    opacity: float = 1.0

    def __post_init__(self) -> None:
        if not self.name or not all(c.isalnum() or c in "_-." for c in self.name):
            raise InvalidFieldError("name", self.name, "a non-empty name of letters, digits and _-.")
        if self.shape not in SHAPES:
            raise InvalidFieldError("shape", self.shape, "one of " + ", ".join(SHAPES))
        n = {"box": 3, "cylinder": 2, "sphere": 1}[self.shape]
        size = tuple(float(s) for s in np.ravel(np.asarray(self.size, dtype=float)))
        if len(size) != n or not all(np.isfinite(s) and s > 0 for s in size):
            what = {"box": "(x, y, z) extents", "cylinder": "(radius, height)", "sphere": "(radius,)"}[self.shape]
            raise InvalidFieldError("size", self.size, f"{n} positive numbers [m] for a {self.shape}: {what}")
        object.__setattr__(self, "size", size)
        T = np.eye(4) if self.T_world_object is None else np.array(self.T_world_object, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not np.allclose(T[3], [0, 0, 0, 1]):
            raise InvalidFieldError("T_world_object", self.T_world_object, "a finite 4x4 homogeneous transform")
        T.setflags(write=False)
        object.__setattr__(self, "T_world_object", T)
        _check_color("color", self.color)
        if not 0.0 < self.opacity <= 1.0:
            raise InvalidFieldError("opacity", self.opacity, "a number in (0, 1]")

    def geometry_key(self) -> tuple[object, ...]:
        """What, besides the pose, defines how the object looks (re-sent to the viewer when it changes)."""
        return (self.shape, self.size, self.color, self.opacity)

    def at(self, T_world_object: Any) -> SceneObject:
        """The same object at another pose."""
        return SceneObject(self.name, self.shape, self.size, T_world_object, self.color, self.opacity)
