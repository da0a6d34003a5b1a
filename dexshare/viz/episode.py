"""Render a whole episode (arrays of joints, keypoints, wrist poses, objects) to a static page with a timeline."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidViewInputError
from dexshare.viz.config import SceneObject, ViewConfig
from dexshare.viz.view import HandView, Recording, ViewFrame

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel


@dataclass(frozen=True)
class EpisodeRender:
    """A rendered episode.

    Attributes:
        path: the HTML file written (``None`` if no path was given).
        html_bytes: size of the page.
        recording: the animation set in the page (frames, fps, hidden / out-of-limit frames in its ``info``).

    """

    path: Path | None
    html_bytes: int
    recording: Recording


def _rows(name: str, value: Any, T: int | None, shape: tuple[int, ...]) -> tuple[list[Any], int]:
    """Split a (T, *shape) array into per-frame rows; rows with a NaN become ``None`` (not drawn that frame)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 + len(shape) or arr.shape[1:] != shape or (T is not None and arr.shape[0] != T):
        want = f"({'T' if T is None else T}, {', '.join(map(str, shape))})"
        raise InvalidViewInputError(name, value, f"an array of shape {want}")
    if np.isinf(arr).any():
        raise InvalidViewInputError(name, value, "no infinite values (NaN rows mark missing frames)")
    rows = [None if np.isnan(r).any() else r for r in arr]
    return rows, arr.shape[0]


def episode_frames(
    robot: RobotModel,
    q_human: Any,
    q_shared: Any,
    keypoints: Any = None,
    T_world_wrist: Any = None,
    T_world_wrist_shared: Any = None,
    objects: Sequence[Sequence[SceneObject]] | None = None,
) -> list[ViewFrame]:
    """Per-frame :class:`ViewFrame` records from episode arrays (see :func:`render_episode`)."""
    qh, T = _rows("q_human", q_human, None, (robot.nq,))
    qs, _ = _rows("q_shared", q_shared, T, (robot.nq,))

    def optional(name: str, value: Any, shape: tuple[int, ...]) -> list[np.ndarray | None]:
        return [None] * T if value is None else _rows(name, value, T, shape)[0]

    kp = optional("keypoints", keypoints, (21, 3))
    wh = optional("T_world_wrist", T_world_wrist, (4, 4))
    ws = optional("T_world_wrist_shared", T_world_wrist_shared, (4, 4))
    if objects is not None and len(objects) != T:
        raise InvalidViewInputError("objects", objects, f"one sequence of SceneObject per frame ({T} frames)")
    objs = [tuple(o) for o in objects] if objects is not None else [()] * T
    if T_world_wrist is not None:  # a missing wrist pose hides its hand (it is not drawn at the identity)
        qh = [None if wh[i] is None else qh[i] for i in range(T)]
        if T_world_wrist_shared is None:
            qs = [None if wh[i] is None else qs[i] for i in range(T)]
    if T_world_wrist_shared is not None:
        qs = [None if ws[i] is None else qs[i] for i in range(T)]
    return [ViewFrame(qh[i], qs[i], kp[i], wh[i], ws[i], objs[i]) for i in range(T)]


def render_episode(
    robot: RobotModel,
    q_human: Any,
    q_shared: Any,
    keypoints: Any = None,
    *,
    T_world_wrist: Any = None,
    T_world_wrist_shared: Any = None,
    objects: Sequence[Sequence[SceneObject]] | None = None,
    fps: float | None = None,
    html: str | Path | None = None,
    config: ViewConfig | None = None,
    title: str = "dexshare episode: human-only vs shared-control hands",
    caption: str | None = None,
) -> EpisodeRender:
    """Render an episode to a self-contained HTML page whose meshcat timeline plays it back.

    Args:
        robot: the robot of the episode.
        q_human: (T, nq) joints of the human-only retargeted actions [rad] (white hand).
        q_shared: (T, nq) joints of the executed shared-control actions [rad] (cyan hand).
        keypoints: (T, 21, 3) human keypoints in the canonical wrist frame [m], or ``None``.
        T_world_wrist: (T, 4, 4) wrist poses of the human-only actions, or ``None`` (identity).
        T_world_wrist_shared: (T, 4, 4) wrist poses of the shared actions, or ``None`` (as ``T_world_wrist``).
        objects: per frame, the task's objects (``SceneObject`` records), or ``None``.
        fps: playback rate [Hz] (default ``config.fps``).
        html: where to write the page (``None``: not written; the size is still reported).
        config: the view's look.
        title: the page's title.
        caption: its bottom-left caption (default: what the colours mean).

    A row with a NaN (q, keypoints or a pose) marks a frame where that input is missing: the part is hidden in
    that frame, and the frame is listed in ``recording.info["hidden_frames"]``.

    Raises:
        InvalidViewInputError: an array of the wrong shape or with infinite values.

    """
    frames = episode_frames(robot, q_human, q_shared, keypoints, T_world_wrist, T_world_wrist_shared, objects)
    view = HandView(robot, config)
    try:
        recording = view.record(frames, fps=fps)
        page = view.html(title=title, caption=caption)
    finally:
        view.close()
    path = None
    if html is not None:
        path = Path(html)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(page, encoding="utf-8")
    return EpisodeRender(path=path, html_bytes=len(page.encode("utf-8")), recording=recording)
