"""The visual meshes of a robot, one triangle mesh per link in that link's frame (from the URDF via yourdfpy)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import RobotError
from dexshare.extras import require

if TYPE_CHECKING:
    import trimesh

    from dexshare.robot.model import RobotModel


@dataclass(frozen=True, eq=False)
class LinkMesh:
    """The visuals of one link merged into one mesh, in the link frame.

    Attributes:
        link: the URDF link (a frame of :meth:`RobotModel.fk`).
        vertices: (V, 3) float32 [m] in the link frame.
        faces: (F, 3) uint32 indices into ``vertices``.

    """

    link: str
    vertices: np.ndarray
    faces: np.ndarray


def _visual_mesh(visual: object, source: str) -> trimesh.Trimesh | None:
    trimesh = require("trimesh", extra="viz")

    geometry = getattr(visual, "geometry", None)
    if geometry is None:
        return None
    if geometry.mesh is not None:
        try:
            loaded = trimesh.load(geometry.mesh.filename, force="mesh")
        except (OSError, ValueError) as exc:
            raise RobotError(f"{source}: cannot load mesh {geometry.mesh.filename}: {exc}") from None
        mesh = loaded if isinstance(loaded, trimesh.Trimesh) else None
        if mesh is None or len(mesh.faces) == 0:
            raise RobotError(f"{source}: mesh {geometry.mesh.filename} holds no triangles")
        mesh = mesh.copy()
        if geometry.mesh.scale is not None:
            scale = np.broadcast_to(np.asarray(geometry.mesh.scale, dtype=float), (3,))
            mesh.apply_transform(np.diag([*scale, 1.0]))
    elif geometry.box is not None:
        mesh = trimesh.creation.box(extents=np.asarray(geometry.box.size, dtype=float))
    elif geometry.cylinder is not None:
        mesh = trimesh.creation.cylinder(radius=geometry.cylinder.radius, height=geometry.cylinder.length, sections=24)
    elif geometry.sphere is not None:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=geometry.sphere.radius)
    else:
        return None
    origin = getattr(visual, "origin", None)
    if origin is not None:
        mesh.apply_transform(np.asarray(origin, dtype=float))
    return mesh


#: The most triangles a robot's meshes are drawn with: CAD exports (LEAP: 1.2 M, OrcaHand: 0.5 M) are clustered
#: down to it so that a page stays a few MB and renders in a headless browser; Allegro (27 k) is left as it is.
MAX_FACES = 120_000


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: merge the vertices of a grid cell, drop collapsed and repeated triangles.

    The cell starts at 1/200 of the mesh's extent and doubles until at most ``max_faces`` triangles remain.
    """
    if len(faces) <= max_faces:
        return vertices, faces
    lo = vertices.min(axis=0)
    cell = max(float(np.ptp(vertices, axis=0).max()) / 200.0, 1e-6)
    while True:
        keys = np.floor((vertices - lo) / cell).astype(np.int64)
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        f = inverse[faces]
        f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
        f = np.unique(f, axis=0)
        if len(f) <= max_faces or cell > 1.0:
            break
        cell *= 2.0
    sums = np.zeros((inverse.max() + 1, 3))
    np.add.at(sums, inverse, vertices)
    counts = np.bincount(inverse)[:, None]
    return (sums / counts).astype(np.float32), f.astype(np.uint32)


def link_meshes(robot: RobotModel) -> list[LinkMesh]:
    """One :class:`LinkMesh` per link of ``robot`` that has visuals (boxes, cylinders, spheres, mesh files).

    Links without visuals are left out; a robot of more than :data:`MAX_FACES` triangles has each link's mesh
    clustered down in proportion (:func:`decimate`). Raises :class:`RobotError` if a mesh file cannot be read or
    the robot has no visual at all.
    """
    import trimesh

    urdf = robot.urdf
    out: list[LinkMesh] = []
    for name, link in urdf.link_map.items():
        if name not in robot.frame_names:
            continue
        source = f"robot {robot.name!r} link {name!r}"
        parts = [m for m in (_visual_mesh(v, source) for v in link.visuals) if m is not None]
        if not parts:
            continue
        merged: Any = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
        out.append(
            LinkMesh(
                link=name,
                vertices=np.ascontiguousarray(merged.vertices, dtype=np.float32),
                faces=np.ascontiguousarray(merged.faces, dtype=np.uint32),
            )
        )
    if not out:
        raise RobotError(f"robot {robot.name!r} has no visual geometry in its URDF to draw")
    total = sum(len(m.faces) for m in out)
    if total > MAX_FACES:
        out = [
            LinkMesh(m.link, *decimate(m.vertices, m.faces, max(12, int(MAX_FACES * len(m.faces) / total))))
            for m in out
        ]
    return out


def hand_extent(robot: RobotModel, meshes: list[LinkMesh]) -> np.ndarray:
    """Axis-aligned (min, max) corners [m], shape (2, 3), of the robot's meshes at its neutral pose (root frame)."""
    poses = robot.fk(robot.neutral(), [m.link for m in meshes])
    pts = [(poses[m.link][:3, :3] @ m.vertices.T).T + poses[m.link][:3, 3] for m in meshes]
    allp = np.concatenate(pts)
    return np.stack([allp.min(axis=0), allp.max(axis=0)])
