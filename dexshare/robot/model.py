"""``RobotModel``: a loaded robot (pinocchio model, limits, named frames, forward kinematics, meshes)."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import (
    FrameNotFoundError,
    HandSideMismatchError,
    InvalidJointsError,
    JointNotFoundError,
    PassiveJointError,
    RobotDescriptionError,
    RobotError,
)
from dexshare.extras import require
from dexshare.robot.config import RobotConfig
from dexshare.robot.urdf import (
    Mimic,
    add_frames,
    apply_mimics,
    load_urdf_xml,
    mirror_urdf,
    read_mimics,
    resolve_urdf_path,
)

if TYPE_CHECKING:
    import pinocchio
    import yourdfpy


def _rpy_to_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


class RobotModel:
    """A robot loaded from its ``robot.yaml`` and URDF.

    ``q`` is always a vector in :attr:`joint_names` order (the config's ``action_joints``); mimic joints are
    filled from their leaders. Poses are 4x4 homogeneous transforms ``T_root_frame`` [m] from the URDF root.

    Attributes:
        config: the validated :class:`RobotConfig`.
        model: the pinocchio model (mimic joints appear as ordinary joints driven from ``q``).
        data: pinocchio data for :attr:`model`; :meth:`fk` writes into it.
        joint_names: the movable joints, in ``q`` order.
        lower, upper: joint limits [rad or m], shape (nq,).
        urdf_path: the URDF file on disk; urdf_xml: its text as used (mesh paths absolute, subtree applied).
        R_palm_human: (3, 3) rotation from the human canonical wrist frame to :attr:`palm_frame`.

    """

    def __init__(self, config: RobotConfig, config_dir: Path) -> None:
        import pinocchio as pin

        self.config = config
        self.config_dir = config_dir
        self.urdf_path = resolve_urdf_path(config.urdf, config_dir, config.name)
        xml = load_urdf_xml(self.urdf_path, config.urdf.root_link, config.urdf.format)
        if config.urdf.mirror:
            xml = mirror_urdf(xml)
        self.urdf_xml = add_frames(xml, config.frames, str(self.urdf_path))
        try:
            self.model: pinocchio.Model = pin.buildModelFromXML(self.urdf_xml)
        except (RuntimeError, ValueError) as exc:
            raise RobotError(f"pinocchio cannot load {self.urdf_path}: {exc}") from None
        self.data: pinocchio.Data = self.model.createData()
        self.mimics: list[Mimic] = read_mimics(self.urdf_xml, config.mimic, str(self.urdf_path))
        if self.mimics:  # the resolved couplings, so that every reader of urdf_xml (yourdfpy, coal) agrees
            self.urdf_xml = apply_mimics(self.urdf_xml, self.mimics)
        mimic_names = {m.joint for m in self.mimics}
        mimic_of = {m.joint: m.leader for m in self.mimics}

        movable = [n for n in list(self.model.names)[1:]]
        for name in movable:
            jid = self.model.getJointId(name)
            if self.model.nqs[jid] != 1 or self.model.nvs[jid] != 1:
                raise RobotError(
                    f"robot {config.name!r}: joint {name!r} has nq={self.model.nqs[jid]}; only revolute and "
                    "prismatic joints are supported (a floating base is added by the wrist retargeter)"
                )
        actuated = [n for n in movable if n not in mimic_names]
        if config.action_joints:
            for name in config.action_joints:
                if name in mimic_of:
                    raise PassiveJointError(name, mimic_of[name], robot=config.name, actuated=actuated)
                if name not in actuated:
                    raise JointNotFoundError(name, actuated, robot=config.name)
            self.joint_names: tuple[str, ...] = tuple(config.action_joints)
        else:
            self.joint_names = tuple(actuated)
        # The pinocchio q index of every joint of q, and of every mimic joint and its leader.
        self._q_index = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in self.joint_names], dtype=int)
        self._fixed = [n for n in actuated if n not in self.joint_names]
        self._mimic_rows = []
        for m in self.mimics:
            if m.leader not in self.joint_names:
                raise JointNotFoundError(m.leader, self.joint_names, robot=config.name)
            self._mimic_rows.append(
                (
                    self.model.idx_qs[self.model.getJointId(m.joint)],
                    self.joint_names.index(m.leader),
                    m.multiplier,
                    m.offset,
                )
            )
        self.lower = np.asarray(self.model.lowerPositionLimit)[self._q_index].astype(float)
        self.upper = np.asarray(self.model.upperPositionLimit)[self._q_index].astype(float)
        # A leader's range is narrowed so that every joint mimicking it stays within its own limits.
        for i, leader, mult, off in self._mimic_rows:
            lo_f, hi_f = self.model.lowerPositionLimit[i], self.model.upperPositionLimit[i]
            if mult == 0.0:
                continue
            a, b = sorted(((lo_f - off) / mult, (hi_f - off) / mult))
            self.lower[leader], self.upper[leader] = max(self.lower[leader], a), min(self.upper[leader], b)
            if not self.lower[leader] < self.upper[leader]:
                raise RobotDescriptionError(
                    str(self.urdf_path),
                    f"joint {self.joint_names[leader]!r}",
                    "no value of this leader keeps the joints that mimic it within their limits",
                )
        self.passive_joint_names: tuple[str, ...] = tuple(m.joint for m in self.mimics)
        self._q_neutral = pin.neutral(self.model)
        for name in self._fixed:  # joints left out of action_joints stay at 0 if in limits, else mid-range
            i = self.model.idx_qs[self.model.getJointId(name)]
            lo, hi = self.model.lowerPositionLimit[i], self.model.upperPositionLimit[i]
            self._q_neutral[i] = 0.0 if lo <= 0.0 <= hi else 0.5 * (lo + hi)

        # Link (BODY) frames win over joint frames of the same name.
        self._frame_ids: dict[str, int] = {}
        for fid, frame in enumerate(self.model.frames):
            if frame.name not in self._frame_ids or frame.type == pin.FrameType.BODY:
                self._frame_ids[frame.name] = fid
        self.frame_names: tuple[str, ...] = tuple(self._frame_ids)
        wanted = [config.wrist_frame, config.palm_frame, *config.fingertips.values(), *config.keypoints]
        for name in wanted:
            if name not in self.frame_names:
                raise FrameNotFoundError(name, self.frame_names, robot=config.name)
        self.named_frames: tuple[str, ...] = tuple(dict.fromkeys(wanted))
        self.R_palm_human = _rpy_to_matrix(config.human_frame_rpy)
        if config.kind == "hand":
            self._check_side(config_dir)

    def _check_side(self, config_dir: Path) -> None:
        """Raise :class:`HandSideMismatchError` if ``side`` and the geometry disagree (index vs the other fingers)."""
        side = self.geometric_side()
        if side is not None and side != self.side:
            raise HandSideMismatchError(
                self.name,
                self.side,
                side,
                source=str(config_dir / "robot.yaml"),
                hint="in the human frame of robot.yaml the index finger's base lies on the other side of the others",
            )

    def finger_bases(self) -> dict[str, np.ndarray]:
        """The base (the first movable joint's origin) of each finger's chain, (3,) [m] in the human canonical frame.

        ``R_palm_human^T R_root_palm^T (p - p_palm)`` at the neutral pose; fingers without a movable joint are left out.
        """
        import pinocchio as pin

        pin.forwardKinematics(self.model, self.data, self.full_q(self.neutral()))
        T_palm = self.fk(self.neutral(), [self.config.palm_frame])[self.config.palm_frame]
        out = {}
        for finger, frame in self.config.fingertips.items():
            jid = self.model.frames[self._frame_ids[frame]].parentJoint
            base = None
            while jid > 0:
                base, jid = jid, self.model.parents[jid]
            if base is None:
                continue
            p = np.array(self.data.oMi[base].translation)
            out[finger] = self.R_palm_human.T @ T_palm[:3, :3].T @ (p - T_palm[:3, 3])
        return out

    def geometric_side(self) -> str | None:
        """``right`` or ``left`` from the geometry (the index base radial (+y) of the others: right), or ``None``.

        ``None`` where the hand has no index finger or no other non-thumb finger to compare it with.
        """
        bases = self.finger_bases()
        others = [bases[f][1] for f in ("middle", "ring", "pinky") if f in bases]
        if "index" not in bases or not others:
            return None
        return "right" if bases["index"][1] > float(np.mean(others)) else "left"

    # ------------------------------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        """Registry name."""
        return self.config.name

    @property
    def kind(self) -> str:
        """hand, gripper or arm."""
        return self.config.kind

    @property
    def side(self) -> str:
        """left, right or none."""
        return self.config.side

    @property
    def nq(self) -> int:
        """Number of joints in ``q``."""
        return len(self.joint_names)

    @property
    def root_frame(self) -> str:
        """The URDF root link: every pose from :meth:`fk` is expressed in it."""
        return str(self.model.frames[1].name) if len(self.model.frames) > 1 else "universe"

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, kind={self.kind}, side={self.side}, nq={self.nq})"

    # ------------------------------------------------------------------------------------------ joints
    def check_q(self, q: Any) -> np.ndarray:
        """Return ``q`` as a float array of shape (nq,); raise :class:`InvalidJointsError` otherwise."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InvalidJointsError(
                f"robot {self.name!r} expects q of shape ({self.nq},) in the order {list(self.joint_names)}, "
                f"got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidJointsError(f"robot {self.name!r}: q has non-finite values: {arr}")
        return arr

    def within_limits(self, q: Any, tol: float = 1e-9) -> bool:
        """Whether ``q`` is within the joint limits (to ``tol``)."""
        arr = self.check_q(q)
        return bool(np.all(arr >= self.lower - tol) and np.all(arr <= self.upper + tol))

    def neutral(self) -> np.ndarray:
        """A configuration inside the limits: 0 where allowed, otherwise the middle of the range."""
        return np.where((self.lower <= 0.0) & (self.upper >= 0.0), 0.0, 0.5 * (self.lower + self.upper))

    def random_q(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random configuration within the joint limits."""
        return rng.uniform(self.lower, self.upper)

    def q_from_joints(self, joints: dict[str, float]) -> np.ndarray:
        """``q`` (nq,) from ``{joint name: value}`` of every actuated joint.

        Raises:
            PassiveJointError: a name is a passive (mimic) joint: command its leader instead.
            JointNotFoundError: a name is not a joint of ``q``.
            InvalidJointsError: an actuated joint is missing, or a value is not finite.

        """
        leaders = {m.joint: m.leader for m in self.mimics}
        for name in joints:
            if name in leaders:
                raise PassiveJointError(name, leaders[name], robot=self.name, actuated=self.joint_names)
            if name not in self.joint_names:
                raise JointNotFoundError(name, self.joint_names, robot=self.name)
        missing = [n for n in self.joint_names if n not in joints]
        if missing:
            raise InvalidJointsError(f"robot {self.name!r}: joint values missing for {missing}")
        return self.check_q([joints[n] for n in self.joint_names])

    def full_q(self, q: Any) -> np.ndarray:
        """The pinocchio configuration (all model joints, mimics filled) for a ``q`` in :attr:`joint_names` order."""
        arr = self.check_q(q)
        full = self._q_neutral.copy()
        full[self._q_index] = arr
        for i, leader, mult, off in self._mimic_rows:
            full[i] = mult * arr[leader] + off
        return full

    # ------------------------------------------------------------------------------------------ kinematics
    def fk(self, q: Any, frames: list[str] | tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """Forward kinematics: ``{frame: T_root_frame}`` (4x4, [m]) for ``frames`` (default: the named frames)."""
        import pinocchio as pin

        names = self.named_frames if frames is None else tuple(frames)
        for name in names:
            if name not in self._frame_ids:
                raise FrameNotFoundError(name, self.frame_names, robot=self.name)
        pin.framesForwardKinematics(self.model, self.data, self.full_q(q))
        return {n: np.array(self.data.oMf[self._frame_ids[n]].homogeneous) for n in names}

    def frame_positions(self, q: Any, frames: list[str] | tuple[str, ...]) -> np.ndarray:
        """Positions [m] of ``frames`` in the root frame, shape (len(frames), 3)."""
        return np.stack([T[:3, 3] for T in self.fk(q, frames).values()])

    # ------------------------------------------------------------------------------------------ meshes
    @functools.cached_property
    def urdf(self) -> yourdfpy.URDF:
        """A yourdfpy handle of the same URDF (meshes, scene graph, an independent FK)."""
        import io

        yourdfpy = require("yourdfpy", extra="viz")

        return yourdfpy.URDF.load(
            io.StringIO(self.urdf_xml),
            filename_handler=lambda fname: fname,
            load_meshes=True,
            build_scene_graph=True,
            mesh_dir=str(self.urdf_path.parent),
        )

    def fk_yourdfpy(self, q: Any, frames: list[str] | tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """Forward kinematics through yourdfpy (an implementation independent of pinocchio), for checking."""
        arr = self.check_q(q)
        urdf = self.urdf
        by_name = dict(zip(self.joint_names, arr, strict=True))
        cfg = [by_name.get(n, 0.0) for n in urdf.actuated_joint_names]
        urdf.update_cfg(cfg)
        names = self.named_frames if frames is None else tuple(frames)
        return {n: np.array(urdf.get_transform(n, urdf.base_link)) for n in names}
