"""Guess a hand's ``robot.yaml`` from its URDF (or MJCF): palm, fingers, fingertips, correspondences, scaling.

``dexshare robots init`` writes what :func:`guess_hand` finds; ``dexshare robots check`` then retargets onto it.

- **Fingers**: the leaf links at the end of chains of movable joints; leaves whose movable joints are a subset of
  another leaf's (a cover on a proximal link) are dropped, and of the leaves of one chain the one farthest from
  the chain's base (a name with ``tip`` first) is its fingertip.
- **Palm**: the joints shared by every finger (a wrist) are left out: the palm is the link after the last one,
  else the model's root.
- **Which finger is which**: the thumb is the finger whose base is farthest from the others'; the others are
  index, middle, ring, pinky by the distance of their bases from the thumb's.
- **Human frame**: +z along the extended non-thumb fingers, +y from the last finger's base to the index's, then
  the palmar side is where the fingers bend to (the tips' motion at half their range): palmar along ``y x z`` is a
  right hand, along ``-(y x z)`` a left one (``side``), and ``human_frame_rpy`` is that frame.
- **Keypoints**: each fingertip, and the joint frame closest to half-way along each finger (the PIP; 40 % for the
  thumb: its MCP): a tip and a PIP per finger fix a finger of up to four joints (more terms cost time).
  **Scaling**: the median ratio of the robot's finger lengths to the ``human_hand`` model's.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import NoFingertipCandidatesError
from dexshare.robot.config import MimicSpec
from dexshare.robot.urdf import load_urdf_xml, read_mimics

#: MediaPipe index of each finger's tip, and of its middle keypoint (PIP; the thumb's MCP).
_TIP = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "pinky": 20}
_MID = {"thumb": 2, "index": 6, "middle": 10, "ring": 14, "pinky": 18}
_BASE = {"thumb": 1, "index": 5, "middle": 9, "ring": 13, "pinky": 17}
_ORDER = ("index", "middle", "ring", "pinky")
_THUMB = re.compile(r"thumb|(^|[^a-z])th(?=[^a-z]|j|tip|base|proximal|middle|distal|hub)")


@dataclass(frozen=True)
class HandGuess:
    """What :func:`guess_hand` found; :meth:`to_yaml` is the ``robot.yaml`` mapping."""

    root_link: str
    side: str
    fingertips: dict[str, str]
    keypoints: dict[str, int]
    human_frame_rpy: tuple[float, float, float]
    scaling: float
    action_joints: tuple[str, ...]
    candidates: dict[str, list[str]] = field(default_factory=dict)

    def to_yaml(self, name: str, urdf: dict[str, Any], description: str = "") -> dict[str, Any]:
        """The ``robot.yaml`` mapping for a robot called ``name`` whose ``urdf`` section is ``urdf``."""
        return {
            "name": name,
            "kind": "hand",
            "side": self.side,
            "description": description,
            "urdf": urdf,
            "wrist_frame": self.root_link,
            "palm_frame": self.root_link,
            "fingertips": dict(self.fingertips),
            "keypoints": dict(self.keypoints),
            "human_frame_rpy": [round(float(a), 6) for a in self.human_frame_rpy],
            "scaling": round(float(self.scaling), 4),
            "action_joints": list(self.action_joints),
        }


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    return (
        float(np.arctan2(R[2, 1], R[2, 2])),
        float(np.arctan2(-R[2, 0], np.hypot(R[2, 1], R[2, 2]))),
        float(np.arctan2(R[1, 0], R[0, 0])),
    )


def _human_keypoints() -> np.ndarray:
    """The ``human_hand`` model's 21 keypoints at its neutral pose (canonical wrist frame), (21, 3) [m]."""
    from dexshare.robot import load_robot

    hand = load_robot("human_hand")
    kp = np.zeros((21, 3))
    frames = list(hand.config.keypoints)
    kp[[hand.config.keypoints[f] for f in frames]] = hand.frame_positions(hand.neutral(), frames)
    return kp


def guess_hand(
    path: str | Path, *, fmt: str = "urdf", root_link: str | None = None, mimic: dict[str, Any] | None = None
) -> HandGuess:
    """Guess the ``robot.yaml`` of the hand in the URDF (``fmt="mjcf"``: MJCF) at ``path``.

    Raises:
        NoFingertipCandidatesError: fewer than two chains of movable joints end in a leaf link.
        RobotDescriptionError: the file fails the URDF checks (:func:`dexshare.robot.urdf.load_urdf_xml`).

    """
    import pinocchio as pin

    path = Path(path)
    source = str(path)
    xml = load_urdf_xml(path, root_link, fmt)
    robot = ET.fromstring(xml)
    specs = {k: v if isinstance(v, MimicSpec) else MimicSpec(**v) for k, v in (mimic or {}).items()}
    mimics = {m.joint: m for m in read_mimics(xml, specs, source)}
    parent_joint: dict[str, ET.Element] = {}
    children: dict[str, list[str]] = {}
    for joint_elem in robot.findall("joint"):
        p, c = joint_elem.find("parent"), joint_elem.find("child")
        if p is None or c is None:
            continue
        parent_joint[c.attrib["link"]] = joint_elem
        children.setdefault(p.attrib["link"], []).append(c.attrib["link"])
    links = [link.attrib["name"] for link in robot.findall("link")]
    movable = {j.attrib["name"] for j in robot.findall("joint") if j.attrib.get("type") in ("revolute", "prismatic")}

    def chain(link: str) -> list[str]:
        out = []
        while link in parent_joint:
            j = parent_joint[link]
            if j.attrib["name"] in movable:
                out.append(j.attrib["name"])
            link = j.find("parent").attrib["link"]  # type: ignore[union-attr]
        return out[::-1]

    leaves = [lk for lk in links if lk not in children and len(chain(lk)) >= 1]
    by_last: dict[str, list[str]] = {}
    for leaf in leaves:
        by_last.setdefault(chain(leaf)[-1], []).append(leaf)
    sets = {last: set(chain(group[0])) for last, group in by_last.items()}
    fingers = [last for last, s in sets.items() if not any(s < o for o in sets.values())]
    if len(fingers) < 2:
        raise NoFingertipCandidatesError(
            source,
            "links",
            f"found {len(fingers)} chain(s) of movable joints ending in a leaf link (need at least two fingers); "
            f"leaves: {', '.join(leaves) or '(none)'}",
        )
    # Joints shared by every finger (a wrist): the palm is the link after the last of them.
    common = chain(by_last[fingers[0]][0])
    for last in fingers[1:]:
        other = chain(by_last[last][0])
        shared = 0
        while shared < min(len(common), len(other)) and common[shared] == other[shared]:
            shared += 1
        common = common[:shared]
    if common:
        after = next(j for j in robot.findall("joint") if j.attrib["name"] == common[-1])
        palm = after.find("child").attrib["link"]  # type: ignore[union-attr]
        return guess_hand(path, fmt=fmt, root_link=palm, mimic=mimic)
    root = next(lk for lk in links if lk not in parent_joint)

    model = pin.buildModelFromXML(xml)
    data = model.createData()
    fid = {model.frames[i].name: i for i in range(len(model.frames)) if model.frames[i].type == pin.FrameType.BODY}
    lo, hi = np.asarray(model.lowerPositionLimit, dtype=float), np.asarray(model.upperPositionLimit, dtype=float)

    def resolved(q: np.ndarray) -> np.ndarray:
        q = q.copy()
        for m in mimics.values():
            q[model.idx_qs[model.getJointId(m.joint)]] = (
                m.multiplier * q[model.idx_qs[model.getJointId(m.leader)]] + m.offset
            )
        return np.clip(q, lo, hi)

    q0 = resolved(np.clip(np.zeros(model.nq), lo, hi))
    far = np.where(np.abs(lo) > np.abs(hi), lo, hi)
    q_bent = resolved(q0 + 0.5 * (far - q0))

    def positions(q: np.ndarray, names: list[str]) -> np.ndarray:
        pin.framesForwardKinematics(model, data, q)
        return np.array([data.oMf[fid[n]].translation for n in names])

    def joint_origin(q: np.ndarray, jname: str) -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        return np.array(data.oMi[model.getJointId(jname)].translation)

    tips, bases = {}, {}
    for last in fingers:
        base = joint_origin(q0, chain(by_last[last][0])[0])
        group = by_last[last]
        dist = np.linalg.norm(positions(q0, group) - base, axis=1)
        order = sorted(range(len(group)), key=lambda i: (-("tip" in group[i].lower()), -dist[i]))
        tips[last], bases[last] = group[order[0]], base
    # Thumb: a name saying so, else the finger whose extended direction deviates most from the others'.
    names = list(tips)
    p_ext = {n: positions(q0, [tips[n]])[0] for n in names}
    d = {n: (p_ext[n] - bases[n]) / max(float(np.linalg.norm(p_ext[n] - bases[n])), 1e-9) for n in names}
    hinted = [n for n in names if _THUMB.search(" ".join([tips[n], *chain(tips[n])]).lower())]
    if len(hinted) == 1:
        thumb = hinted[0]
    else:
        dev = [float(d[n] @ np.mean([d[o] for o in names if o != n], axis=0)) for n in names]
        thumb = names[int(np.argmin(dev))]
    # The others along their row (the principal axis of their bases), from the end nearest the thumb tip.
    rest = [n for n in names if n != thumb]
    row = np.array([bases[n] for n in rest])
    axis = np.linalg.svd(row - row.mean(axis=0))[2][0] if len(rest) > 1 else np.zeros(3)
    proj = {n: float((bases[n] - row.mean(axis=0)) @ axis) for n in rest}
    t = float((p_ext[thumb] - row.mean(axis=0)) @ axis)  # the extended thumb tip: it lies on the index side
    rest.sort(key=lambda n: abs(proj[n] - t))
    words = {n: " ".join([tips[n], *chain(tips[n])]).lower() for n in rest}
    hint = {
        n: next((f for f in _ORDER if f in words[n] or (f == "pinky" and "little" in words[n])), None) for n in rest
    }
    if all(hint.values()) and len(set(hint.values())) == len(rest):  # the names say which finger is which
        rest.sort(key=lambda n: _ORDER.index(str(hint[n])))
    finger_of = {thumb: "thumb", **{n: f for n, f in zip(rest, _ORDER, strict=False)}}
    fingers = [n for n in names if n in finger_of]
    tip_frames = [tips[n] for n in fingers]
    p0, p1 = positions(q0, tip_frames), positions(q_bent, tip_frames)
    others = [i for i, n in enumerate(fingers) if finger_of[n] != "thumb"]
    z = np.mean([(p0[i] - bases[fingers[i]]) / np.linalg.norm(p0[i] - bases[fingers[i]]) for i in others], axis=0)
    z /= np.linalg.norm(z)
    first, last_f = bases[rest[0]], bases[rest[-1]]
    y = first - last_f if len(rest) > 1 else bases[thumb] - bases[rest[0]]
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    flex = float(np.mean([(p1[i] - p0[i]) @ x for i in others]))
    side = "right" if flex > 0 else "left"
    if side == "left":
        y, x = -y, -x
    R = np.column_stack([x, y, z])  # human axes in the palm frame: R_palm_human
    # Keypoints: the tip, and the joint frame nearest to half-way (40 % for the thumb) along the finger.
    keypoints: dict[str, int] = {}
    for n in fingers:
        f = finger_of[n]
        keypoints[tips[n]] = _TIP[f]
    scales = []
    human = _human_keypoints()
    for n in fingers:
        f = finger_of[n]
        js = chain(tips[n])
        length = float(np.linalg.norm(positions(q0, [tips[n]])[0] - bases[n]))
        # The PIP (thumb: MCP) half-way along the finger.
        for frac, index in [(0.4 if f == "thumb" else 0.5, _MID[f])]:
            best, best_d = None, np.inf
            for j in js[1:]:
                joint = next(e for e in robot.findall("joint") if e.attrib["name"] == j)
                child = joint.find("child").attrib["link"]  # type: ignore[union-attr]
                r = float(np.linalg.norm(joint_origin(q0, j) - bases[n]))
                if abs(r - frac * length) < best_d and r > 1e-4 and child not in keypoints:
                    best, best_d = child, abs(r - frac * length)
            if best is not None and best != tips[n]:
                keypoints[best] = index
        if f != "thumb":
            scales.append(length / float(np.linalg.norm(human[_TIP[f]] - human[_BASE[f]])))
    actuated = tuple(
        j.attrib["name"]
        for j in robot.findall("joint")
        if j.attrib["name"] in movable and j.attrib["name"] not in mimics
    )
    ordered_tips = {f: tips[n] for f in ("thumb", *_ORDER) for n in fingers if finger_of[n] == f}
    return HandGuess(
        root_link=root if root_link is None else root_link,
        side=side,
        fingertips=ordered_tips,
        keypoints=dict(sorted(keypoints.items(), key=lambda kv: (kv[1] not in _TIP.values(), kv[1]))),
        human_frame_rpy=_rpy(R),
        scaling=float(np.median(scales)) if scales else 1.0,
        action_joints=actuated,
        candidates={finger_of[n]: by_last[n] for n in fingers},
    )
