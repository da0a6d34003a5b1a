"""Meshcat views of the human-only (white) and shared-control (cyan) hands, live or as static HTML pages.

``HandView(robot).update(...)`` draws one frame, ``record(frames)`` sets a timeline, ``to_html(path)`` writes a
self-contained page. ``MeshcatServer`` is a meshcat server bound to 127.0.0.1 only. meshcat, trimesh and
yourdfpy are imported when a view is first built.
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "HAND_BONES": "dexshare.viz.config",
    "EpisodeRender": "dexshare.viz.episode",
    "HandView": "dexshare.viz.view",
    "MeshcatServer": "dexshare.viz.server",
    "Recording": "dexshare.viz.frames",
    "SceneObject": "dexshare.viz.config",
    "TaskObjects": "dexshare.viz.objects",
    "ViewConfig": "dexshare.viz.config",
    "ViewFrame": "dexshare.viz.frames",
    "ViewUpdate": "dexshare.viz.frames",
    "palm_facing_wrist_pose": "dexshare.viz.frames",
    "render_episode": "dexshare.viz.episode",
    "synthetic_grasp_episode": "dexshare.viz.demo",
    "task_objects": "dexshare.viz.objects",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
