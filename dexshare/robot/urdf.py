"""URDF text handling: resolving a robot's model file, extracting a subtree, checking it, reading mimic joints.

The checks name the file and the element: a link with two parents or a closed chain (:class:`KinematicLoopError`),
a movable joint without finite limits (:class:`JointLimitsError`), a mesh that does not resolve
(:class:`MeshNotFoundError`), a mimic leader that is not there (:class:`MimicLeaderNotFoundError`) and mimic joints
that follow each other in a cycle (:class:`MimicCycleError`). An MJCF model is turned into URDF text first
(:mod:`dexshare.robot.mjcf`).
"""

from __future__ import annotations

import importlib.util
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dexshare.errors import (
    FrameNotFoundError,
    HandPackageNotFoundError,
    JointLimitsError,
    KinematicLoopError,
    MeshNotFoundError,
    MimicCycleError,
    MimicLeaderNotFoundError,
    RobotError,
    UrdfNotFoundError,
)
from dexshare.paths import example_robot_data_share
from dexshare.robot.config import FrameSpec, MimicSpec, UrdfSource

PACKAGE_PREFIX = "package://"


@dataclass(frozen=True)
class Mimic:
    """A URDF mimic joint: q[joint] = multiplier * q[leader] + offset."""

    joint: str
    leader: str
    multiplier: float
    offset: float


def package_dir(package: str, robot: str = "") -> Path:
    """The folder of the installed Python package ``package``; :class:`HandPackageNotFoundError` if absent."""
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.submodule_search_locations:
        raise HandPackageNotFoundError(package, robot)
    return Path(next(iter(spec.submodule_search_locations)))


def resolve_urdf_path(urdf: UrdfSource, config_dir: Path, robot: str = "") -> Path:
    """The absolute path of a robot's model file; raises :class:`UrdfNotFoundError` if it does not exist."""
    if urdf.source == "example-robot-data":
        path = example_robot_data_share() / "example-robot-data" / urdf.path
        hint = "looked inside the installed example-robot-data package"
    elif urdf.source == "package":
        path = package_dir(str(urdf.package), robot) / urdf.path
        hint = f"looked inside the installed {urdf.package} package"
    else:
        path = Path(urdf.path)
        if not path.is_absolute():
            path = config_dir / path
        hint = "relative paths are taken from the folder of the robot.yaml"
    if not path.is_file():
        raise UrdfNotFoundError(str(path), hint=hint)
    return path


def resolve_package_uri(uri: str, urdf_dir: Path) -> str:
    """Turn a URDF mesh filename (``package://pkg/rel``, absolute, or relative) into an absolute path."""
    if uri.startswith(PACKAGE_PREFIX):
        rest = uri[len(PACKAGE_PREFIX) :]
        if rest.startswith("example-robot-data/"):
            return str(example_robot_data_share() / rest)
        return str(urdf_dir / rest.split("/", 1)[-1])
    if uri.startswith("file://"):
        return uri[len("file://") :]
    path = Path(uri)
    return str(path if path.is_absolute() else urdf_dir / path)


def load_urdf_xml(path: Path, root_link: str | None = None, fmt: str = "urdf") -> str:
    """Read a URDF (or an MJCF, ``fmt="mjcf"``), made absolute, subtree kept, checked.

    Mesh paths become absolute, only the subtree of ``root_link`` is kept if given, and what is kept is checked
    (tree, joint limits, meshes).

    Raises:
        RobotError: not valid XML. KinematicLoopError, JointLimitsError, MeshNotFoundError: see the module.
        MjcfFeatureError: an MJCF feature that cannot be expressed as URDF.

    """
    if fmt == "mjcf":
        from dexshare.robot.mjcf import mjcf_to_urdf

        robot = ET.fromstring(mjcf_to_urdf(path, root_link))
        root_link = None  # the extraction kept the subtree already
    else:
        try:
            robot = ET.parse(path).getroot()
        except ET.ParseError as exc:
            raise RobotError(f"{path}: not valid URDF XML: {exc}") from None
    check_tree(robot, str(path))
    for mesh in robot.iter("mesh"):
        if "filename" in mesh.attrib:
            mesh.set("filename", resolve_package_uri(mesh.attrib["filename"], path.parent))
    if root_link is not None:
        _keep_subtree(robot, root_link, str(path))
    check_limits(robot, str(path))
    check_meshes(robot, str(path))
    return ET.tostring(robot, encoding="unicode")


def check_tree(robot: ET.Element, source: str) -> None:
    """Raise :class:`KinematicLoopError` if a link has two parent joints or the joints close a chain."""
    parent_of: dict[str, str] = {}
    for joint in robot.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        c, p = child.attrib.get("link", ""), parent.attrib.get("link", "")
        if c in parent_of:
            raise KinematicLoopError(
                source,
                f"joint {joint.attrib.get('name')!r}",
                f"link {c!r} already has the parent joint {parent_of[c]!r}; a URDF is a tree (one parent per link)",
            )
        parent_of[c] = joint.attrib.get("name", "")
        if c == p:
            raise KinematicLoopError(source, f"joint {joint.attrib.get('name')!r}", f"link {c!r} is its own parent")
    parent_link = {
        j.find("child").attrib.get("link", ""): j.find("parent").attrib.get("link", "")  # type: ignore[union-attr]
        for j in robot.findall("joint")
        if j.find("parent") is not None and j.find("child") is not None
    }
    for start in parent_link:
        seen, link = {start}, start
        while link in parent_link:
            link = parent_link[link]
            if link in seen:
                raise KinematicLoopError(
                    source, f"link {start!r}", f"its chain of parent joints comes back to link {link!r}"
                )
            seen.add(link)


def check_limits(robot: ET.Element, source: str) -> None:
    """Raise :class:`JointLimitsError` for a movable joint (revolute, prismatic, continuous) without finite limits."""
    for joint in robot.findall("joint"):
        kind, name = joint.attrib.get("type", ""), joint.attrib.get("name", "")
        if kind == "continuous":
            raise JointLimitsError(
                source, f"joint {name!r}", "a continuous joint has no limits; make it revolute with <limit lower upper>"
            )
        if kind not in ("revolute", "prismatic"):
            continue
        limit = joint.find("limit")
        try:
            lo = float(limit.attrib["lower"]) if limit is not None else math.nan
            hi = float(limit.attrib["upper"]) if limit is not None else math.nan
        except (KeyError, ValueError):
            lo = hi = math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise JointLimitsError(
                source, f"joint {name!r}", f"a {kind} joint needs <limit lower=... upper=...> with lower < upper"
            )


def check_meshes(robot: ET.Element, source: str) -> None:
    """Raise :class:`MeshNotFoundError` for a mesh (already made absolute) that is not a file."""
    for link in robot.findall("link"):
        for part in ("visual", "collision"):
            for elem in link.findall(part):
                for mesh in elem.iter("mesh"):
                    filename = mesh.attrib.get("filename", "")
                    if not Path(filename).is_file():
                        raise MeshNotFoundError(
                            source,
                            f"link {link.attrib.get('name')!r} {part} mesh",
                            f"{filename!r} does not resolve to a file",
                        )


def _keep_subtree(robot: ET.Element, root_link: str, source: str) -> None:
    links = {link.attrib["name"] for link in robot.findall("link")}
    if root_link not in links:
        raise FrameNotFoundError(root_link, links, robot=source)
    children: dict[str, list[ET.Element]] = {}
    for joint in robot.findall("joint"):
        parent = joint.find("parent")
        if parent is not None:
            children.setdefault(parent.attrib["link"], []).append(joint)
    keep_links, keep_joints, stack = {root_link}, set(), [root_link]
    while stack:
        for joint in children.get(stack.pop(), []):
            child = joint.find("child")
            if child is None:
                continue
            keep_joints.add(joint.attrib["name"])
            keep_links.add(child.attrib["link"])
            stack.append(child.attrib["link"])
    for elem in list(robot):
        if elem.tag == "link" and elem.attrib["name"] not in keep_links:
            robot.remove(elem)
        elif elem.tag == "joint" and elem.attrib["name"] not in keep_joints:
            robot.remove(elem)
        elif elem.tag in ("transmission", "gazebo"):
            robot.remove(elem)


def read_mimics(urdf_xml: str, overrides: Mapping[str, MimicSpec] | None = None, source: str = "") -> list[Mimic]:
    """The mimic joints of a URDF, with ``robot.yaml``'s ``mimic`` added or replacing, each driven by an actuated joint.

    A mimic of a mimic is composed through it.

    Raises:
        MimicLeaderNotFoundError: a mimic names a joint the URDF lacks (lists the movable joints).
        MimicCycleError: mimics follow each other in a cycle.

    """
    robot = ET.fromstring(urdf_xml)
    movable = [j.attrib["name"] for j in robot.findall("joint") if j.attrib.get("type") not in ("fixed", "floating")]
    direct: dict[str, tuple[str, float, float]] = {}
    for joint in robot.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            direct[joint.attrib["name"]] = (
                mimic.attrib.get("joint", ""),
                float(mimic.attrib.get("multiplier", 1.0)),
                float(mimic.attrib.get("offset", 0.0)),
            )
    for name, spec in (overrides or {}).items():
        if name not in movable:
            raise MimicLeaderNotFoundError(
                source, f"robot.yaml mimic.{name}", f"no movable joint {name!r}; movable joints: {', '.join(movable)}"
            )
        direct[name] = (spec.joint, spec.multiplier, spec.offset)
    for name, (leader, _, _) in direct.items():
        if leader not in movable:
            raise MimicLeaderNotFoundError(
                source,
                f"joint {name!r} <mimic joint={leader!r}>",
                f"no movable joint {leader!r}; movable joints: {', '.join(movable)} (robot.yaml mimic can name it)",
            )
    out = []
    for name in direct:
        leader, mult, off = direct[name]
        chain = [name]
        while leader in direct:  # compose: q_leader = m2 q_root + o2  ->  q = m (m2 q_root + o2) + o
            if leader in chain:
                raise MimicCycleError(source, f"joint {name!r}", "mimic cycle " + " -> ".join([*chain, leader]))
            chain.append(leader)
            leader, m2, o2 = direct[leader]
            mult, off = mult * m2, mult * o2 + off
        out.append(Mimic(joint=name, leader=leader, multiplier=mult, offset=off))
    return out


def add_frames(urdf_xml: str, frames: Mapping[str, FrameSpec], source: str = "") -> str:
    """``urdf_xml`` with each frame of ``frames`` added as a link fixed to its parent (``robot.yaml`` ``frames``).

    Raises:
        FrameNotFoundError: a parent link is not in the model, or the name is taken (lists the links).

    """
    if not frames:
        return urdf_xml
    robot = ET.fromstring(urdf_xml)
    links = {link.attrib["name"] for link in robot.findall("link")}
    for name, spec in frames.items():
        if spec.parent not in links:
            raise FrameNotFoundError(spec.parent, links, robot=source)
        if name in links:
            raise FrameNotFoundError(f"{name} (already a link: pick a new name)", links, robot=source)
        ET.SubElement(robot, "link", name=name)
        joint = ET.SubElement(robot, "joint", name=f"{name}_frame", type="fixed")
        ET.SubElement(joint, "parent", link=spec.parent)
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(joint, "origin", xyz=" ".join(repr(float(v)) for v in spec.xyz), rpy="0 0 0")
    return ET.tostring(robot, encoding="unicode")


def apply_mimics(urdf_xml: str, mimics: list[Mimic]) -> str:
    """``urdf_xml`` with every ``<mimic>`` tag set to the resolved couplings (leader actuated), others removed."""
    robot = ET.fromstring(urdf_xml)
    by_joint = {m.joint: m for m in mimics}
    for joint in robot.findall("joint"):
        for tag in joint.findall("mimic"):
            joint.remove(tag)
        m = by_joint.get(joint.attrib.get("name", ""))
        if m is not None:
            ET.SubElement(joint, "mimic", joint=m.leader, multiplier=repr(m.multiplier), offset=repr(m.offset))
    return ET.tostring(robot, encoding="unicode")


_S = np.diag([1.0, -1.0, 1.0])


def _rpy_matrix(rpy: list[float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]) @ \
        np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])  # fmt: skip


def _matrix_rpy(R: np.ndarray) -> list[float]:
    return [
        float(np.arctan2(R[2, 1], R[2, 2])),
        float(np.arctan2(-R[2, 0], np.hypot(R[2, 1], R[2, 2]))),
        float(np.arctan2(R[1, 0], R[0, 0])),
    ]


def _floats(text: str | None, n: int = 3) -> list[float]:
    return [float(v) for v in text.split()] if text else [0.0] * n


def _mirror_origin(elem: ET.Element) -> None:
    origin = elem.find("origin")
    if origin is None:
        return
    xyz = _S @ np.array(_floats(origin.attrib.get("xyz")))
    R = _S @ _rpy_matrix(_floats(origin.attrib.get("rpy"))) @ _S
    origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    origin.set("rpy", " ".join(repr(v) for v in _matrix_rpy(R)))


def mirror_urdf(urdf_xml: str) -> str:
    """The model reflected through the x-z plane of its root, so that FK of the mirror at ``q`` is ``S FK(q) S``.

    ``T -> S T S`` (S = diag(1, -1, 1)) for every joint, visual, collision and inertial origin; meshes scaled by
    -1 in y; a revolute axis ``a -> -S a`` (an axial vector) and a prismatic one ``a -> S a``.
    """
    robot = ET.fromstring(urdf_xml)
    for joint in robot.findall("joint"):
        _mirror_origin(joint)
        axis = joint.find("axis")
        if axis is not None:
            a = _S @ np.array(_floats(axis.attrib.get("xyz"), 3))
            if joint.attrib.get("type") in ("revolute", "continuous"):
                a = -a
            axis.set("xyz", " ".join(repr(float(v)) for v in a))
    for link in robot.findall("link"):
        for part in ("visual", "collision"):
            for elem in link.findall(part):
                _mirror_origin(elem)
                for mesh in elem.iter("mesh"):
                    scale = _floats(mesh.attrib.get("scale"), 3) if mesh.attrib.get("scale") else [1.0, 1.0, 1.0]
                    mesh.set("scale", " ".join(repr(v) for v in (scale[0], -scale[1], scale[2])))
        inertial = link.find("inertial")
        if inertial is not None:
            _mirror_origin(inertial)
            inertia = inertial.find("inertia")
            if inertia is not None:
                for key in ("ixy", "iyz"):
                    if key in inertia.attrib:
                        inertia.set(key, repr(-float(inertia.attrib[key])))
    return ET.tostring(robot, encoding="unicode")
