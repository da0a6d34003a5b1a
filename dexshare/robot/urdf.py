"""URDF text handling: resolving a robot's URDF, extracting a subtree, reading mimic joints."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from dexshare.errors import FrameNotFoundError, RobotError, UrdfNotFoundError
from dexshare.paths import example_robot_data_share
from dexshare.robot.config import UrdfSource

PACKAGE_PREFIX = "package://"


@dataclass(frozen=True)
class Mimic:
    """A URDF mimic joint: q[joint] = multiplier * q[leader] + offset."""

    joint: str
    leader: str
    multiplier: float
    offset: float


def resolve_urdf_path(urdf: UrdfSource, config_dir: Path) -> Path:
    """The absolute path of a robot's URDF file; raises :class:`UrdfNotFoundError` if it does not exist."""
    if urdf.source == "example-robot-data":
        path = example_robot_data_share() / "example-robot-data" / urdf.path
        hint = "looked inside the installed example-robot-data package"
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


def load_urdf_xml(path: Path, root_link: str | None = None) -> str:
    """Read a URDF, rewrite mesh paths to absolute ones, and optionally keep only the subtree of ``root_link``."""
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise RobotError(f"{path}: not valid URDF XML: {exc}") from None
    robot = tree.getroot()
    for mesh in robot.iter("mesh"):
        if "filename" in mesh.attrib:
            mesh.set("filename", resolve_package_uri(mesh.attrib["filename"], path.parent))
    if root_link is not None:
        _keep_subtree(robot, root_link, str(path))
    return ET.tostring(robot, encoding="unicode")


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


def read_mimics(urdf_xml: str) -> list[Mimic]:
    """The mimic joints declared in a URDF."""
    robot = ET.fromstring(urdf_xml)
    out = []
    for joint in robot.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            out.append(
                Mimic(
                    joint=joint.attrib["name"],
                    leader=mimic.attrib["joint"],
                    multiplier=float(mimic.attrib.get("multiplier", 1.0)),
                    offset=float(mimic.attrib.get("offset", 0.0)),
                )
            )
    return out
