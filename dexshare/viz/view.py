"""``HandView``: a meshcat scene of the human-only (white) and shared-control (cyan) robot hands.

The figure of the method: the robot hand driven by the human-only retargeted action beside (or overlaid on)
the same hand driven by the shared-control action, with the human keypoint skeleton and the task's objects.

Scene tree (meshcat paths under ``/meshcat/dexshare``)::

    human/                  column of the human-only hand (offset to the left in ``side_by_side``)
        robot/              T_world_root of the hand: places its wrist frame at ``T_world_wrist``
            <link>          T_root_link from forward kinematics; the link's mesh, white
        skeleton_live       the 21 keypoints and 20 bones as one mesh, re-sent by each update (one command)
        skeleton/kp_<i>, bone_<j>   the same as separate nodes, moved by a recording's timeline
    shared/                 column of the shared-control hand (to the right), with the task objects
        robot/<link>        cyan
        objects/<name>      primitives from :class:`SceneObject` records

Each link's mesh is sent once; an update only sends the transforms that changed and the skeleton mesh. The
skeleton overlays the white hand where the retargeter aims the keypoints: each finger from the robot's finger
base, rotated by ``R_palm_human`` and scaled by the robot's ``scaling`` (``HandView.skeleton_points``); the palm
is not scaled from the robot's palm origin, which put the tips about 1.5x past an Allegro hand's.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidJointsError, InvalidViewInputError
from dexshare.extras import require
from dexshare.viz.config import HAND_BONES, SceneObject, ViewConfig
from dexshare.viz.meshes import LinkMesh, hand_extent, link_meshes
from dexshare.viz.scene import MeshcatScene, OfflineScene, SceneSink

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel
    from dexshare.viz.server import MeshcatServer
from dexshare.viz.frames import (
    _EYE_DIRECTION,
    COLUMNS,
    Recording,
    ViewFrame,
    ViewUpdate,
    _bone_transform,
    _keypoints,
    _objects,
    _pose,
    _skeleton_mesh,
    _skeleton_template,
)


class HandView:
    """A meshcat view of the human-only (white) and shared-control (cyan) hands of one robot.

    Args:
        robot: the robot drawn for both actions (``dexshare.load_robot(...)``).
        config: how it looks (layout, colours, background, ...).
        live: start a meshcat server on 127.0.0.1 for this view (closed by :meth:`close`); open
            :attr:`web_url` in a browser to watch.
        server: draw on this running :class:`~dexshare.viz.MeshcatServer` instead (not closed by the view).
        sink: draw into this :class:`SceneSink` instead (advanced: tests, custom transports).

    Without ``live``, ``server`` or ``sink`` the scene is kept in memory only, for :meth:`to_html`.

    Example::

        view = HandView(load_robot("allegro_right"), live=True)
        view.update(q_human=q_h, q_shared=q_s, keypoints=kp, T_world_wrist=T, objects=[cube])
        view.record(frames)           # a timeline of the episode
        view.to_html("episode.html")  # a self-contained page

    """

    def __init__(
        self,
        robot: RobotModel,
        config: ViewConfig | None = None,
        *,
        live: bool = False,
        server: MeshcatServer | None = None,
        sink: SceneSink | None = None,
    ) -> None:
        require("meshcat", extra="viz")
        self.robot = robot
        self.config = config or ViewConfig()
        self._owned_server: MeshcatServer | None = None
        if sink is None:
            if server is None and live:
                from dexshare.viz.server import MeshcatServer

                server = self._owned_server = MeshcatServer()
            sink = MeshcatScene(server.zmq_url) if server is not None else OfflineScene()
        self.sink = sink
        self.server = server
        self.meshes: list[LinkMesh] = link_meshes(robot)
        self._links = [m.link for m in self.meshes]
        self._wrist = robot.config.wrist_frame
        self._palm = robot.config.palm_frame
        self._fk_frames = list(dict.fromkeys([*self._links, self._wrist, self._palm]))
        self._extent = hand_extent(robot, self.meshes)
        size = self._extent[1] - self._extent[0]
        self.spacing = self.config.spacing or float(1.25 * max(size[0], size[1], 0.5 * size[2]))
        self._offsets = {"human": np.eye(4), "shared": np.eye(4)}
        if self.config.layout == "side_by_side":
            self._offsets["human"][1, 3] = -0.5 * self.spacing
            self._offsets["shared"][1, 3] = 0.5 * self.spacing
        self._last: dict[str, np.ndarray] = {}
        self._visible: dict[str, bool] = {}
        self._objects: dict[str, SceneObject] = {}
        self._camera_set = False
        self._skeleton_template = _skeleton_template(self.config)
        self._correspondence = None
        if robot.kind == "hand":  # the skeleton is drawn where the retargeter aims the keypoints
            from dexshare.retarget.hand import hand_correspondence

            self._correspondence = hand_correspondence(robot, robot.config.scaling)
        self._setup()

    def skeleton_points(self, keypoints: Any, T_world_root: Any = None) -> np.ndarray:
        """The skeleton's 21 points (21, 3) [m] for canonical keypoints: in the robot's root frame, or the world's.

        A hand's skeleton follows :func:`dexshare.retarget.hand.keypoints_in_robot` (each finger from the robot's
        finger base, scaled by ``robot.yaml`` ``scaling``); another robot's is ``scaling * R_palm_human @ kp`` in
        its palm frame.
        """
        kp = np.asarray(keypoints, dtype=float)
        if self._correspondence is not None:
            from dexshare.retarget.hand import keypoints_in_robot

            pts = keypoints_in_robot(self._correspondence, kp)
        else:
            T_root_palm = self.robot.fk(self.robot.neutral(), [self._palm])[self._palm]
            pts_palm = self.robot.config.scaling * (self.robot.R_palm_human @ kp.T).T
            pts = pts_palm @ T_root_palm[:3, :3].T + T_root_palm[:3, 3]
        if T_world_root is None:
            return pts
        T = np.asarray(T_world_root, dtype=float)
        return pts @ T[:3, :3].T + T[:3, 3]

    # ------------------------------------------------------------------------------------------ scene set-up
    @staticmethod
    def _path(*parts: str) -> Any:
        from meshcat.path import Path as MeshcatPath

        return MeshcatPath(("meshcat", "dexshare", *parts))

    def _send(self, command: Any) -> None:
        self.sink.send(command)

    def _set_object(self, path: tuple[str, ...], geometry: Any, material: Any) -> None:
        from meshcat.commands import SetObject

        self._send(SetObject(geometry, material, self._path(*path)))

    def _set_property(self, path: Any, key: str, value: Any) -> None:
        from meshcat.commands import SetProperty

        self._send(SetProperty(key, value, path))

    def _setup(self) -> None:
        import meshcat.geometry as g
        from meshcat.commands import Delete
        from meshcat.path import Path as MeshcatPath

        cfg = self.config
        self._send(Delete(self._path()))
        self._set_property(MeshcatPath(("Background",)), "top_color", list(cfg.background_top))
        self._set_property(MeshcatPath(("Background",)), "bottom_color", list(cfg.background_bottom))
        self._set_property(MeshcatPath(("Grid",)), "visible", cfg.show_grid)
        self._set_property(MeshcatPath(("Axes",)), "visible", False)
        colors = {"human": cfg.human_color, "shared": cfg.shared_color}
        opacity = {"human": cfg.human_opacity, "shared": 1.0}
        for column in COLUMNS:
            material = g.MeshPhongMaterial(
                color=colors[column], opacity=opacity[column], transparent=opacity[column] < 1.0, shininess=30
            )
            for mesh in self.meshes:
                geometry = g.TriangularMeshGeometry(mesh.vertices, mesh.faces)
                self._set_object((column, "robot", mesh.link), geometry, material)
            self._set_transform((column,), self._offsets[column])
        kp_material = g.MeshLambertMaterial(color=cfg.keypoint_color)
        bone_material = g.MeshLambertMaterial(color=cfg.bone_color)
        for i in range(21):
            self._set_object(("human", "skeleton", f"kp_{i}"), g.Sphere(cfg.keypoint_radius), kp_material)
        for j in range(len(HAND_BONES)):
            self._set_object(("human", "skeleton", f"bone_{j}"), g.Cylinder(1.0, cfg.bone_radius), bone_material)
        self._set_visible(("human", "skeleton"), False)  # the recorded skeleton; shown by a recording's timeline
        self.update(q_human=self.robot.neutral(), q_shared=self.robot.neutral())

    def _set_transform(self, path: tuple[str, ...], T: np.ndarray) -> int:
        key = "/".join(path)
        last = self._last.get(key)
        T = np.asarray(T, dtype=float)
        if last is not None and last.tobytes() == T.tobytes():  # bytes: much faster than array_equal; -0.0 resends
            return 0
        self._last[key] = T.copy()
        self.sink.send_transform("/meshcat/dexshare/" + key, T)
        return 1

    def _set_visible(self, path: tuple[str, ...], visible: bool) -> int:
        key = "/".join(path)
        if self._visible.get(key, True) == visible:
            return 0
        self._visible[key] = visible
        self._set_property(self._path(*path), "visible", visible)
        return 1

    # ------------------------------------------------------------------------------------------ camera
    def set_camera(self, target: Any = None, eye: Any = None) -> None:
        """Point the default camera at ``target`` [m, world] from ``eye`` [m, world].

        ``None`` frames both hands at their last drawn poses, looking from +x (the palm side of a hand whose
        wrist frame is the identity), slightly from above.
        """
        from meshcat.path import Path as MeshcatPath

        centres = []
        for column in COLUMNS:
            T = self._offsets[column] @ self._last.get(f"{column}/robot", np.eye(4))
            centres.append(T[:3, :3] @ self._extent.mean(axis=0) + T[:3, 3])
        t = np.mean(centres, axis=0) if target is None else np.asarray(target, dtype=float)
        if eye is None:
            size = self._extent[1] - self._extent[0]
            span = max(float(np.linalg.norm(centres[1] - centres[0])) + float(size.max()), float(size.max()))
            distance = self.config.camera_distance or max(1.05 * span, 2.0 * float(size.max()))
            e = t + distance * _EYE_DIRECTION
        else:
            e = np.asarray(eye, dtype=float)
        if t.shape != (3,) or e.shape != (3,) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(e))):
            raise InvalidViewInputError("camera target/eye", (target, eye), "finite 3-vectors [m]")
        rig = np.eye(4)
        rig[:3, 3] = t
        from meshcat.commands import SetTransform

        self._send(SetTransform(rig, MeshcatPath(("Cameras", "default"))))
        d = e - t  # the camera sits in meshcat's y-up "rotated" frame: (x, y, z)_world -> (x, z, -y)
        self._set_property(MeshcatPath(("Cameras", "default", "rotated", "<object>")), "position", [d[0], d[2], -d[1]])
        self._camera_set = True

    # ------------------------------------------------------------------------------------------ drawing
    def _check_q(self, q: Any, what: str) -> np.ndarray | None:
        if q is None:
            return None
        try:
            return self.robot.check_q(q)
        except InvalidJointsError as exc:
            raise InvalidViewInputError(what, q, f"({self.robot.nq},) joints of {self.robot.name}: {exc}") from None

    def _frame_state(
        self, frame: ViewFrame, bones: bool = True
    ) -> tuple[dict[tuple[str, ...], tuple[np.ndarray, np.ndarray | None]], dict[str, bool], list[str]]:
        """Transforms (pose, scale or None) per path, visibility per part, and out-of-limit hands of a frame."""
        qs = {"human": self._check_q(frame.q_human, "q_human"), "shared": self._check_q(frame.q_shared, "q_shared")}
        T_wrist = _pose(frame.T_world_wrist, "T_world_wrist")
        T_wrists = {"human": T_wrist, "shared": T_wrist}
        if frame.T_world_wrist_shared is not None:
            T_wrists["shared"] = _pose(frame.T_world_wrist_shared, "T_world_wrist_shared")
        kp = _keypoints(frame.keypoints)
        out: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray | None]] = {}
        visible = {"human": qs["human"] is not None, "shared": qs["shared"] is not None, "skeleton": kp is not None}
        out_of_limits = []
        T_world_root_human = None
        for column in COLUMNS:
            q = qs[column]
            if q is None:
                continue
            if not self.robot.within_limits(q):
                out_of_limits.append(column)
            poses = self.robot.fk(q, self._fk_frames)
            T_world_root = T_wrists[column] @ np.linalg.inv(poses[self._wrist])
            out[(column, "robot")] = (T_world_root, None)
            for link in self._links:
                out[(column, "robot", link)] = (poses[link], None)
            if column == "human":
                T_world_root_human = T_world_root
        if kp is not None:
            if T_world_root_human is None:  # no white hand: the skeleton sits at the human wrist pose itself
                T_root_wrist = self.robot.fk(self.robot.neutral(), [self._wrist])[self._wrist]
                T_world_root_human = T_wrist @ np.linalg.inv(T_root_wrist)
            pts = self.skeleton_points(kp, T_world_root_human)
            for i, p in enumerate(pts):
                T = np.eye(4)
                T[:3, 3] = p
                out[("human", "skeleton", f"kp_{i}")] = (T, None)
            for j, (a, b) in enumerate(HAND_BONES if bones else ()):
                out[("human", "skeleton", f"bone_{j}")] = _bone_transform(pts[a], pts[b])
        return out, visible, out_of_limits

    @staticmethod
    def _part_path(part: str, live: bool = False) -> tuple[str, ...]:
        if part == "skeleton":
            return ("human", "skeleton_live") if live else ("human", "skeleton")
        return (part, "robot")

    def _draw_live_skeleton(self, transforms: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray | None]]) -> int:
        """Send the skeleton as one mesh (one command instead of 41 transforms): the live path of :meth:`update`."""
        import meshcat.geometry as g

        pts = np.stack([transforms[("human", "skeleton", f"kp_{i}")][0][:3, 3] for i in range(21)])
        vertices, faces, colors = _skeleton_mesh(self._skeleton_template, pts)
        material = g.MeshLambertMaterial(vertexColors=True)
        self._set_object(("human", "skeleton_live"), g.TriangularMeshGeometry(vertices, faces, colors), material)
        return 1

    def _draw_object(self, obj: SceneObject) -> int:
        import meshcat.geometry as g

        sent = 0
        known = self._objects.get(obj.name)
        if known is None or known.geometry_key() != obj.geometry_key():
            if obj.shape == "box":
                geometry: Any = g.Box(list(obj.size))
            elif obj.shape == "sphere":
                geometry = g.Sphere(obj.size[0])
            else:
                geometry = g.Cylinder(obj.size[1], obj.size[0])
            material = g.MeshLambertMaterial(color=obj.color, opacity=obj.opacity, transparent=obj.opacity < 1.0)
            self._set_object(("shared", "objects", obj.name), geometry, material)
            self._last.pop(f"shared/objects/{obj.name}", None)
            sent += 1
        self._objects[obj.name] = obj
        return sent + self._set_transform(("shared", "objects", obj.name), self._object_pose(obj))

    @staticmethod
    def _object_pose(obj: SceneObject) -> np.ndarray:
        T = np.array(obj.T_world_object)
        if obj.shape == "cylinder":  # meshcat cylinders run along their local y; SceneObject's along z
            T = T @ np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
        return T

    def update(
        self,
        q_human: Any = None,
        q_shared: Any = None,
        keypoints: Any = None,
        T_world_wrist: Any = None,
        T_world_wrist_shared: Any = None,
        objects: Iterable[SceneObject] | Mapping[str, SceneObject] | None = None,
    ) -> ViewUpdate:
        """Draw one frame: see :class:`ViewFrame` for the arguments; ``None`` hides that part for this frame.

        Objects drawn earlier but not given now stay at their last pose and are listed in
        ``info["stale_objects"]``; remove them with :meth:`remove_object`. A q outside the joint limits is drawn
        as given (listed in ``info["out_of_limits"]``).

        The frame's commands (the transforms that changed, the skeleton, visibility) go to the sink as one batch:
        one request to a live server.

        Raises:
            InvalidViewInputError: an array has the wrong shape or non-finite values.

        """
        frame = ViewFrame(q_human, q_shared, keypoints, T_world_wrist, T_world_wrist_shared, _objects(objects))
        with self.sink.batch():  # one request to the server per frame
            return self._draw(frame)

    def _draw(self, frame: ViewFrame) -> ViewUpdate:
        transforms, visible, out_of_limits = self._frame_state(frame, bones=False)
        sent = self._set_visible(("human", "skeleton"), False)
        for part, on in visible.items():
            if not on:
                sent += self._set_visible(self._part_path(part, live=True), False)
        for path, (T, _) in transforms.items():
            if path[1] != "skeleton":
                sent += self._set_transform(path, T)
        if visible["skeleton"]:
            sent += self._draw_live_skeleton(transforms)
        for part, on in visible.items():
            if on:
                sent += self._set_visible(self._part_path(part, live=True), True)
        for obj in frame.objects:
            sent += self._draw_object(obj)
        if not self._camera_set:
            self.set_camera()
            sent += 2
        given = {o.name for o in frame.objects}
        info: dict[str, Any] = {
            "out_of_limits": out_of_limits,
            "stale_objects": sorted(n for n in self._objects if n not in given),
        }
        return ViewUpdate(commands=sent, hidden=tuple(p for p, on in visible.items() if not on), info=info)

    def forget_sent(self) -> None:
        """Forget which transforms and visibilities were sent: the next :meth:`update` sends them all again.

        For a server that may have missed commands (it did not answer one): the next update redraws the frame.
        """
        self._last.clear()
        self._visible.clear()

    def remove_object(self, name: str) -> None:
        """Remove a task object from the scene."""
        from meshcat.commands import Delete

        if name not in self._objects:
            raise InvalidViewInputError("object name", name, "one of the drawn objects: " + ", ".join(self._objects))
        self._send(Delete(self._path("shared", "objects", name)))
        del self._objects[name]
        self._last.pop(f"shared/objects/{name}", None)

    # ------------------------------------------------------------------------------------------ recording
    def record(
        self, frames: Sequence[ViewFrame], *, fps: float | None = None, play: bool = True, repetitions: int = 1
    ) -> Recording:
        """Set the scene's animation (meshcat's timeline, with play/pause and a time slider) to ``frames``.

        Every part is keyed in every frame: a part whose input is ``None`` in a frame is hidden in that frame.
        The static scene is left at the first frame.

        Raises:
            InvalidViewInputError: no frames, a malformed frame, or an object that changes shape within the
                recording.

        """
        from meshcat.animation import Animation
        from meshcat.commands import SetAnimation

        if len(frames) == 0:
            raise InvalidViewInputError("frames", frames, "at least one ViewFrame")
        for i, f in enumerate(frames):
            if not isinstance(f, ViewFrame):
                raise InvalidViewInputError(f"frames[{i}]", f, "a ViewFrame")
        rate = float(fps or self.config.fps)
        if not 0 < rate <= 1000:
            raise InvalidViewInputError("fps", rate, "a frame rate in (0, 1000] Hz")
        objects: dict[str, SceneObject] = {}
        for f in frames:
            for obj in _objects(f.objects):
                first = objects.setdefault(obj.name, obj)
                if first.geometry_key() != obj.geometry_key():
                    raise InvalidViewInputError(
                        f"object {obj.name!r}",
                        obj.geometry_key(),
                        f"the same shape, size and colour in every frame "
                        f"of a recording (first: {first.geometry_key()})",
                    )
        # Draw the first frame statically (and every object once) so that every animated path exists.
        self.update(frames[0].q_human, frames[0].q_shared, frames[0].keypoints, frames[0].T_world_wrist,
                    frames[0].T_world_wrist_shared, list(objects.values()))  # fmt: skip
        self._set_visible(("human", "skeleton_live"), False)
        self._set_visible(("human", "skeleton"), True)
        animation = Animation(default_framerate=rate)
        root = self._path()
        out_of_limits: dict[str, list[int]] = {"human": [], "shared": []}
        hidden: dict[str, list[int]] = {"human": [], "shared": [], "skeleton": []}
        last: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray | None]] = {}
        from meshcat.path import Path as MeshcatPath

        def track(i: int, parts: tuple[str, ...]) -> Any:
            from meshcat.animation import AnimationFrameVisualizer

            return AnimationFrameVisualizer(animation, MeshcatPath((*root.entries, *parts)), i)

        for i, f in enumerate(frames):
            transforms, visible, bad = self._frame_state(f)
            for column in bad:
                out_of_limits[column].append(i)
            for part, on in visible.items():
                if not on:
                    hidden[part].append(i)
                track(i, self._part_path(part)).set_property("visible", "boolean", bool(on))
            for path, (T, scale) in transforms.items():
                last[path] = (T, scale)
            for path, (T, scale) in last.items():  # hidden parts keep their last pose (invisible anyway)
                t = track(i, path)
                t.set_transform(T)
                if path[-1].startswith("bone_"):
                    t.set_property("scale", "vector3", [float(s) for s in (scale if scale is not None else (1, 1, 1))])
            present = {o.name: o for o in _objects(f.objects)}
            for name in objects:
                t = track(i, ("shared", "objects", name))
                t.set_property("visible", "boolean", name in present)
                if name in present:
                    t.set_transform(self._object_pose(present[name]))
        self._send(SetAnimation(animation, play=play, repetitions=repetitions))
        info = {
            "out_of_limits_frames": {k: v for k, v in out_of_limits.items() if v},
            "hidden_frames": {k: v for k, v in hidden.items() if v},
        }
        return Recording(
            n_frames=len(frames),
            fps=rate,
            duration_s=(len(frames) - 1) / rate,
            animated_paths=len(animation.clips),
            info=info,
        )

    # ------------------------------------------------------------------------------------------ export
    def html(self, *, title: str = "dexshare: human-only vs shared-control hands", caption: str | None = None) -> str:
        """The scene (and its animation, if recorded) as a self-contained HTML page."""
        from dexshare.viz.html import static_html

        if caption is None:
            caption = f"{self.robot.name}: white = human-only retargeted action, cyan = shared-control action"
        return static_html(self.sink.scene_commands(), title=title, caption=caption)

    def to_html(self, path: str | Path, **kwargs: Any) -> Path:
        """Write :meth:`html` to ``path`` (parent folders created); return the path."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(self.html(**kwargs), encoding="utf-8")
        return out

    # ------------------------------------------------------------------------------------------ lifetime
    @property
    def web_url(self) -> str | None:
        """The live viewer's address (``None`` for an offline view)."""
        return self.server.web_url if self.server is not None else None

    def close(self) -> None:
        """Close the connection, and the server if this view started it."""
        self.sink.close()
        if self._owned_server is not None:
            self._owned_server.close()
            self._owned_server = None

    def __enter__(self) -> HandView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        where = self.web_url or "offline"
        return f"HandView({self.robot.name!r}, layout={self.config.layout}, {where})"
