"""``DexshareSim``: a dexshare MuJoCo task as a LeRobot ``Robot`` (no hardware: the whole LeRobot pipeline runs).

- ``observation_features``: the task's state, one float per element (``wrist_pos[0]``, ...: the names of
  ``dexshare.teleop.stream.feature_names(task.spec.obs_layout)``), and one ``(height, width, 3)`` image per camera.
- ``action_features``: the task's action (``dp[0..2]``, ``dr[0..2]``, then ``q_fingers[i]`` or ``width``).
- ``send_action`` steps the task by one control period (the task runs at ``fps``); an action missing a feature or
  holding a non-finite value raises ``InvalidActionError`` naming the valid features.

**Episodes.** LeRobot's recorder ends an episode by time (``episode_time_s``), then runs ``reset_time_s`` of reset,
and tells the robot neither. The robot keeps the same clock: from its first observation of an episode, after
``episode_time_s`` it is in the reset time (the task is reset at once, with the next seed, and actions are
ignored), and after ``reset_time_s`` more the next observation starts the next episode (with a reset time of 0 the
task resets at that observation). A success is logged and kept in :attr:`DexshareSim.episodes`; with
``hold_on_success`` the task stops moving until the episode ends.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from typing import Any

import numpy as np
from lerobot.robots.robot import Robot

from lerobot_robot_dexshare.config_dexshare_sim import DexshareSimConfig

log = logging.getLogger(__name__)


def recorder_times(config: DexshareSimConfig) -> tuple[float, float]:
    """(episode time, reset time) [s]: the config's, else ``lerobot-record``'s command line, else its defaults."""
    from lerobot.configs import parser
    from lerobot.scripts.lerobot_record import DatasetRecordConfig

    defaults = {f.name: f.default for f in dataclasses.fields(DatasetRecordConfig)}
    out = []
    for name in ("episode_time_s", "reset_time_s"):
        value = getattr(config, name)
        if value is None:
            given = parser.parse_arg(f"dataset.{name}")
            value = float(given) if given is not None else float(defaults[name])
        out.append(float(value))
    return out[0], out[1]


class DexshareSim(Robot):
    """A dexshare simulated task as a LeRobot robot (see the module docstring).

    Raises:
        UnknownTaskError: ``task`` is not a registered task (lists them), at construction.
        UnknownChoiceError: a camera the scene does not have, or an image size it cannot render, at ``connect()``.
        InvalidFieldError: ``fps`` outside (0, 1000] or a negative episode or reset time, at construction.

    """

    config_class = DexshareSimConfig
    name = "dexshare_sim"

    def __init__(self, config: DexshareSimConfig) -> None:
        from dexshare.errors import InvalidFieldError
        from dexshare.teleop.session import make_teleop_task
        from dexshare.teleop.stream import feature_names

        super().__init__(config)
        self.config = config
        self.task = make_teleop_task(config.task, float(config.fps))  # UnknownTaskError lists the tasks
        self.episode_time_s, self.reset_time_s = recorder_times(config)
        for name, value in (("episode_time_s", self.episode_time_s), ("reset_time_s", self.reset_time_s)):
            if not (math.isfinite(value) and value >= 0):
                raise InvalidFieldError(name, value, "a time >= 0 [s]")
        self.state_names = feature_names(self.task.spec.obs_layout)
        self.action_names = feature_names(self.task.spec.action_layout)
        self.cameras = {name: (config.height, config.width, 3) for name in config.camera_names}
        self.episodes: list[dict[str, Any]] = []
        self._connected = False
        self._link: Any = None
        self._obs = np.zeros(self.task.obs_size, dtype=np.float32)
        self._success = False
        self._episode = 0
        self._t0: float | None = None
        self._in_reset = False
        self._steps = 0
        self._renderer: Any = None

    # ------------------------------------------------------------------------------------------ features
    @property
    def observation_features(self) -> dict[str, Any]:
        """The state floats, then one ``(height, width, 3)`` image per camera."""
        return {**dict.fromkeys(self.state_names, float), **self.cameras}

    @property
    def action_features(self) -> dict[str, Any]:
        """The action floats, in the task's action order."""
        return dict.fromkeys(self.action_names, float)

    @property
    def is_connected(self) -> bool:
        """Whether :meth:`connect` was called (and not :meth:`disconnect`)."""
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        """Always: a simulation needs no calibration."""
        return True

    @property
    def success(self) -> bool:
        """The task's success after the last step of the current episode."""
        return self._success

    # ------------------------------------------------------------------------------------------ life cycle
    def connect(self, calibrate: bool = True) -> None:
        """Reset the task (episode 0), check the cameras by rendering once, and publish the link."""
        from dexshare.teleop import link

        self._reset(0)
        self._open_renderer()
        self._link = link.SimLink(
            task=self.task.name,
            robot=self.task.spec.robot,
            action_names=self.action_names,
            state_size=self.task.obs_size,
            control_hz=float(self.task.spec.control_hz),
            initial_tail=np.asarray(self._info["fingers_cmd"], dtype=float).copy(),
        )
        self._link.publish_state(self._obs, 0)
        link.publish(self.config.link, self._link)
        self._connected = True

    def calibrate(self) -> None:
        """Nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    def disconnect(self) -> None:
        """Withdraw the link and release the renderers."""
        from dexshare.teleop import link

        if self._t0 is not None and not self._in_reset:
            self._end_episode()
        link.withdraw(self.config.link, self._link)
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.task.close()
        self._connected = False

    def _open_renderer(self) -> None:
        """One offscreen renderer for every camera, without shadows or reflections (cheap on a CPU)."""
        from dexshare.errors import UnknownChoiceError
        from dexshare.extras import require

        os.environ.setdefault("MUJOCO_GL", "egl")  # headless, as MujocoTask.render
        mujoco = require("mujoco", extra="sim")
        model = self.task.model
        valid = [model.camera(i).name for i in range(model.ncam)]
        for name in self.cameras:
            if name not in valid:
                raise UnknownChoiceError("camera", name, valid)
        w, h = self.config.width, self.config.height
        max_w, max_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if not (16 <= w <= max_w and 16 <= h <= max_h):
            raise UnknownChoiceError("render size", (w, h), [f"width in 16..{max_w}, height in 16..{max_h}"])
        model.vis.quality.shadowsize = 0
        self._renderer = mujoco.Renderer(model, height=h, width=w)
        for name in self.cameras:
            self._render(name)

    def _render(self, camera: str) -> np.ndarray:
        import mujoco

        r = self._renderer
        r.update_scene(self.task.data, camera=camera)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return np.asarray(r.render(), dtype=np.uint8).copy()

    def _reset(self, episode: int) -> None:
        self._obs, self._info = self.task.reset(self.config.seed + episode)
        self._success = False
        self._steps = 0
        if self._link is not None:
            self._link.initial_tail = np.asarray(self._info["fingers_cmd"], dtype=float).copy()

    def _end_episode(self) -> None:
        row = {"episode": self._episode, "success": self._success, "steps": self._steps}
        self.episodes.append(row)
        log.info("dexshare_sim %s episode %d: success=%s after %d steps", self.task.name, *row.values())

    def _clock(self) -> None:
        """Follow the recorder's episode / reset times (see the module docstring)."""
        now = time.monotonic()
        if self._t0 is None:
            self._t0 = now
            return
        elapsed = now - self._t0
        if elapsed >= self.episode_time_s + self.reset_time_s:
            if not self._in_reset:
                self._end_episode()
            self._episode += 1
            if not (self._in_reset and self.reset_time_s > 0):
                self._reset(self._episode)
            self._t0, self._in_reset = now, False
        elif elapsed >= self.episode_time_s and not self._in_reset:
            self._end_episode()
            self._in_reset = True
            if self.reset_time_s > 0:
                self._reset(self._episode + 1)

    # ------------------------------------------------------------------------------------------ I/O
    def get_observation(self) -> dict[str, Any]:
        """The task's state (one float per name) and the rendered camera images (uint8 ``(H, W, 3)``)."""
        if not self._connected:
            from dexshare.errors import TaskNotResetError

            raise TaskNotResetError(f"{self}: call connect() before get_observation()")
        self._clock()
        out: dict[str, Any] = {n: float(v) for n, v in zip(self.state_names, self._obs, strict=True)}
        for name in self.cameras:
            out[name] = self._render(name)
        self._link.publish_state(self._obs, self._episode)
        return out

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        """Step the task by one control period with ``action`` (the action features); returns what was applied."""
        from dexshare.errors import InvalidActionError

        if not self._connected:
            from dexshare.errors import TaskNotResetError

            raise TaskNotResetError(f"{self}: call connect() before send_action()")
        missing = [n for n in self.action_names if n not in action]
        if missing:
            raise InvalidActionError(
                f"the action lacks {missing}; valid action features: {list(self.action_names)}", task=self.task.name
            )
        a = np.array([action[n] for n in self.action_names], dtype=float)
        a, _clipped = self.task.check_action(a)  # non-finite values raise; out-of-bound parts are clipped
        if self._in_reset or (self._success and self.config.hold_on_success):
            return dict(zip(self.action_names, (0.0,) * 6 + tuple(self._info["fingers_cmd"]), strict=True))
        self._obs, _reward, _terminated, _truncated, self._info = self.task.step(a)
        self._steps += 1
        if self._info["success"] and not self._success:
            log.info("dexshare_sim %s episode %d: success at step %d", self.task.name, self._episode, self._steps)
        self._success = bool(self._info["success"])
        return dict(zip(self.action_names, (float(x) for x in a), strict=True))
