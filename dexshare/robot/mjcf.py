"""An MJCF model (or one body's subtree of it) as URDF text, at load time, through MuJoCo's compiler.

MuJoCo compiles the file (includes, defaults, ``<compiler angle>``, mesh scales all applied); the subtree of one
body is then written as URDF: a link per body, a revolute or prismatic joint per hinge or slide joint (several
joints of one body become a chain of links named ``<body>__<joint>``; a joint away from the body origin gets a
fixed joint back to the body frame), a fixed link per site, the mesh geoms as visuals and the colliding geoms
as collisions. Meshes are written, as MuJoCo compiled them, to OBJ files in the user cache
(``dexshare.paths.user_cache_dir() / "mjcf"``). A joint equality ``q1 = c0 + c1 q2`` becomes a URDF mimic.

What URDF cannot express raises :class:`~dexshare.errors.MjcfFeatureError` with the file and the element: a ball
or free joint inside the subtree, a non-linear joint coupling, a tendon equality on its joints. An unlimited
joint is written without ``<limit>``, so that the URDF checks name it (:class:`~dexshare.errors.JointLimitsError`).
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import FrameNotFoundError, MjcfFeatureError
from dexshare.extras import require
from dexshare.geometry import quat_to_mat
from dexshare.paths import user_cache_dir


def _fmt(v: Any) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll, pitch, yaw of a rotation (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    return np.array(
        [np.arctan2(R[2, 1], R[2, 2]), np.arctan2(-R[2, 0], np.hypot(R[2, 1], R[2, 2])), np.arctan2(R[1, 0], R[0, 0])]
    )


def _origin(parent: ET.Element, pos: Any, R: np.ndarray | None = None) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(pos), rpy=_fmt(_rpy(R) if R is not None else np.zeros(3)))


def _cache_dir(path: Path) -> Path:
    st = path.stat()
    key = hashlib.sha1(f"{path.resolve()}|{st.st_mtime_ns}|{st.st_size}".encode()).hexdigest()[:16]
    return user_cache_dir() / "mjcf" / key


def _write_obj(target: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    if target.is_file():
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(target)


def mjcf_to_urdf(path: Path, root_body: str | None = None) -> str:
    """URDF text of the subtree of ``root_body`` (default: every body under the world) of the MJCF ``path``.

    Raises:
        MjcfFeatureError: MuJoCo cannot compile the file, or the subtree uses what URDF cannot express.
        FrameNotFoundError: no body is named ``root_body`` (the bodies are listed).

    """
    mujoco = require("mujoco", extra="sim")
    source = str(path)
    try:
        m = mujoco.MjModel.from_xml_path(source)
    except ValueError as exc:
        raise MjcfFeatureError(source, "mujoco", f"MuJoCo cannot compile it: {exc}") from None
    obj = mujoco.mjtObj

    def name(kind: Any, i: int, prefix: str) -> str:
        return mujoco.mj_id2name(m, kind, i) or f"{prefix}{i}"

    bodies = [name(obj.mjOBJ_BODY, b, "body") for b in range(m.nbody)]
    if root_body is None:
        root, robot_name = 0, "world"
    else:
        if root_body not in bodies:
            raise FrameNotFoundError(root_body, bodies[1:], robot=source)
        root, robot_name = bodies.index(root_body), root_body
    keep = [root]
    for b in range(root + 1, m.nbody):
        if int(m.body_parentid[b]) in keep:
            keep.append(b)
    robot = ET.Element("robot", name=robot_name)
    cache = _cache_dir(path)
    joint_names: dict[int, str] = {}
    for b in keep:
        link = ET.SubElement(robot, "link", name=bodies[b])
        _geoms(m, mujoco, b, link, cache, name)
        for s in range(m.nsite):
            if int(m.site_bodyid[s]) == b:
                sname = name(obj.mjOBJ_SITE, s, "site")
                ET.SubElement(robot, "link", name=sname)
                joint = ET.SubElement(robot, "joint", name=f"{sname}_site", type="fixed")
                ET.SubElement(joint, "parent", link=bodies[b])
                ET.SubElement(joint, "child", link=sname)
                _origin(joint, m.site_pos[s], quat_to_mat(m.site_quat[s]))
        if b == root:
            continue
        parent = bodies[int(m.body_parentid[b])]
        T_pos, T_R = np.asarray(m.body_pos[b], dtype=float), quat_to_mat(m.body_quat[b])
        jadr, jnum = int(m.body_jntadr[b]), int(m.body_jntnum[b])
        if jnum == 0:
            joint = ET.SubElement(robot, "joint", name=f"{bodies[b]}_fixed", type="fixed")
            ET.SubElement(joint, "parent", link=parent)
            ET.SubElement(joint, "child", link=bodies[b])
            _origin(joint, T_pos, T_R)
            continue
        prev = parent
        for k, j in enumerate(range(jadr, jadr + jnum)):
            jname = name(obj.mjOBJ_JOINT, j, "joint")
            joint_names[j] = jname
            jtype = int(m.jnt_type[j])
            if jtype not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise MjcfFeatureError(
                    source, f"body {bodies[b]!r} joint {jname!r}", "a ball or free joint has no URDF equivalent"
                )
            jpos = np.asarray(m.jnt_pos[j], dtype=float)
            last = k == jnum - 1
            off_axis = bool(np.linalg.norm(jpos) > 1e-12)
            child = bodies[b] if last and not off_axis else f"{bodies[b]}__{jname}"
            if child != bodies[b]:
                ET.SubElement(robot, "link", name=child)
            kind = "revolute" if jtype == int(mujoco.mjtJoint.mjJNT_HINGE) else "prismatic"
            joint = ET.SubElement(robot, "joint", name=jname, type=kind)
            ET.SubElement(joint, "parent", link=prev)
            ET.SubElement(joint, "child", link=child)
            if k == 0:
                _origin(joint, T_pos + T_R @ jpos, T_R)
            else:
                _origin(joint, jpos)
            ET.SubElement(joint, "axis", xyz=_fmt(m.jnt_axis[j]))
            if bool(m.jnt_limited[j]):
                lo, hi = m.jnt_range[j]
                ET.SubElement(joint, "limit", lower=_fmt(lo), upper=_fmt(hi), effort="10", velocity="10")
            prev = child
            if off_axis:  # back from the joint's anchor to the body frame
                nxt = bodies[b] if last else f"{bodies[b]}__{jname}__body"
                if nxt != bodies[b]:
                    ET.SubElement(robot, "link", name=nxt)
                back = ET.SubElement(robot, "joint", name=f"{jname}__anchor", type="fixed")
                ET.SubElement(back, "parent", link=prev)
                ET.SubElement(back, "child", link=nxt)
                _origin(back, -jpos)
                prev = nxt
    _equalities(m, mujoco, robot, joint_names, source, name)
    return ET.tostring(robot, encoding="unicode")


def _geoms(m: Any, mujoco: Any, b: int, link: ET.Element, cache: Path, name: Any) -> None:
    gt = mujoco.mjtGeom
    for g in range(m.ngeom):
        if int(m.geom_bodyid[g]) != b:
            continue
        gtype, size = int(m.geom_type[g]), m.geom_size[g]
        collides = bool(m.geom_contype[g] or m.geom_conaffinity[g])
        shape = ET.Element("geometry")
        if gtype == int(gt.mjGEOM_MESH):
            mid = int(m.geom_dataid[g])
            va, vn, fa, fn = (
                int(x) for x in (m.mesh_vertadr[mid], m.mesh_vertnum[mid], m.mesh_faceadr[mid], m.mesh_facenum[mid])
            )
            target = cache / f"{name(mujoco.mjtObj.mjOBJ_MESH, mid, 'mesh')}.obj"
            _write_obj(target, np.asarray(m.mesh_vert[va : va + vn]), np.asarray(m.mesh_face[fa : fa + fn]))
            ET.SubElement(shape, "mesh", filename=str(target))
            parts = ["visual", "collision"] if collides else ["visual"]
        elif gtype == int(gt.mjGEOM_BOX):
            ET.SubElement(shape, "box", size=_fmt(2 * size))
            parts = ["collision"] if collides else []
        elif gtype == int(gt.mjGEOM_SPHERE):
            ET.SubElement(shape, "sphere", radius=_fmt(size[0]))
            parts = ["collision"] if collides else []
        elif gtype in (int(gt.mjGEOM_CAPSULE), int(gt.mjGEOM_CYLINDER)):
            ET.SubElement(shape, "cylinder", radius=_fmt(size[0]), length=_fmt(2 * size[1]))
            parts = ["collision"] if collides else []
        else:
            parts = []  # planes, ellipsoids, height fields: not part of a hand's URDF
        for part in parts:
            elem = ET.SubElement(link, part)
            _origin(elem, m.geom_pos[g], quat_to_mat(m.geom_quat[g]))
            elem.append(shape)


def _equalities(m: Any, mujoco: Any, robot: ET.Element, joint_names: dict[int, str], source: str, name: Any) -> None:
    eq = mujoco.mjtEq
    for e in range(m.neq):
        etype, a, b = int(m.eq_type[e]), int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        ename = name(mujoco.mjtObj.mjOBJ_EQUALITY, e, "equality")
        if etype == int(eq.mjEQ_JOINT) and a in joint_names:
            c = np.asarray(m.eq_data[e][:5], dtype=float)
            if b < 0 or b not in joint_names or np.any(np.abs(c[2:]) > 1e-12):
                raise MjcfFeatureError(
                    source,
                    f"equality {ename!r}",
                    "only a linear coupling q1 = c0 + c1 q2 of two kept joints is a mimic",
                )
            for joint in robot.findall("joint"):
                if joint.attrib["name"] == joint_names[a]:
                    ET.SubElement(joint, "mimic", joint=joint_names[b], multiplier=_fmt(c[1]), offset=_fmt(c[0]))
        elif etype == int(eq.mjEQ_TENDON) and m.eq_active0[e]:
            raise MjcfFeatureError(source, f"equality {ename!r}", "a tendon equality has no URDF equivalent")
