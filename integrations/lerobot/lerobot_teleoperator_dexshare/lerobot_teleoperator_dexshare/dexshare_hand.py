"""``DexshareHand``: dexshare's hand tracking, retargeting and shared control as a LeRobot ``Teleoperator``.

``get_action()`` takes the next frame of the source through MediaPipe, the One-Euro filter, the tracking guard
and the robot's retargeter (:class:`dexshare.teleop.stream.HandActionStream`, the next frame estimated in a
thread meanwhile) and returns the action under the robot's feature names (``dp[0..2]``, ``dr[0..2]``, then
``q_fingers[i]`` or ``width``), as a :class:`DexshareAction`: a plain ``dict`` of floats whose ``info`` says
``held`` / ``tracking_lost`` / ``source_ended``, the effective ``gamma`` and the frame.

- A lost hand holds the last command (zero wrist delta); the end of a video does too (``source_ended``). A
  camera that stops delivering frames raises ``VideoSourceError`` from ``get_action``: ``lerobot-record`` then
  stops, keeps the episodes it saved and drops the one in progress.
- With ``agent``, the agent shares control at ``gamma`` (or typed commands with ``keys``); its state is the
  dexshare simulated robot's (``--robot.type=dexshare_sim``, found through :mod:`dexshare.teleop.link`). γ ramps
  at ``gamma_rate`` per second, so entering or leaving shared control never makes the command jump; at γ = 0 the
  actions are those without an agent, bit for bit.

Bad input raises at ``connect()``, before any motion: an unknown robot (``UnknownRobotError``), a source that
does not open (``VideoSourceError``), a linked robot whose action features are not the retargeter's
(``ActionFeaturesMismatchError``), an agent for another task (``AgentTaskMismatchError``), γ outside [0, 1]
(``InvalidGammaError``) or above 0 without an agent (``AgentRequiredError``); each lists the valid choices.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator

from lerobot_teleoperator_dexshare.config_dexshare_hand import DexshareHandConfig

log = logging.getLogger(__name__)


class DexshareAction(dict):
    """A LeRobot action (feature name -> float) with ``info``: what the stream did for it (not sent to the robot)."""

    info: dict[str, Any]

    def __init__(self, values: Any, info: dict[str, Any]) -> None:
        super().__init__(values)
        self.info = info


def _task_sizes() -> dict[str, tuple[int, int]]:
    """Every registered task's (state size, action size)."""
    from dexshare.sim import list_tasks, make

    sizes = {}
    for name in list_tasks():
        task = make(name)
        sizes[name] = (task.obs_size, task.action_size)
        task.close()
    return sizes


class DexshareHand(Teleoperator):
    """The hand teleoperator (see the module docstring)."""

    config_class = DexshareHandConfig
    name = "dexshare_hand"

    def __init__(self, config: DexshareHandConfig) -> None:
        super().__init__(config)
        self.config = config
        self._robot: Any = None
        self._stream: Any = None
        self._primed: Any = None
        self._link: Any = None
        self._episode = 0
        self.ratio: Any = None
        self.agent: Any = None
        self.last_info: dict[str, Any] = {}
        self.counts = {"actions": 0, "held": 0, "shared": 0, "gamma_max": 0.0}

    # ------------------------------------------------------------------------------------------ features
    def _robot_model(self) -> Any:
        if self._robot is None:
            from dexshare.robot import load_robot

            self._robot = load_robot(self.config.robot)  # UnknownRobotError lists the registered robots
        return self._robot

    @property
    def action_names(self) -> tuple[str, ...]:
        """The action feature names of the robot retargeted to, in order."""
        from dexshare.teleop.stream import action_layout, feature_names

        return feature_names(action_layout(self._robot_model()))

    @property
    def action_features(self) -> dict[str, type]:
        """One float per action name."""
        return dict.fromkeys(self.action_names, float)

    @property
    def feedback_features(self) -> dict[str, type]:
        """None: the teleoperator takes no feedback."""
        return {}

    @property
    def is_connected(self) -> bool:
        """Whether the source is open."""
        return self._stream is not None

    @property
    def is_calibrated(self) -> bool:
        """Always: nothing to calibrate."""
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    # ------------------------------------------------------------------------------------------ connect
    def connect(self, calibrate: bool = True) -> None:
        """Check everything (see the module docstring), open the source and read its first frame."""
        from dexshare.errors import ActionFeaturesMismatchError, HandPackageNotFoundError, TeleopError
        from dexshare.retarget import load_retargeter
        from dexshare.retarget.pipeline import RetargetPipeline
        from dexshare.robot import list_robots, load_robot
        from dexshare.teleop import link as links
        from dexshare.teleop.session import FRONT_CAMERA
        from dexshare.teleop.stream import HandActionStream, StreamConfig, action_layout, feature_names

        cfg = self.config
        robot = self._robot_model()
        names = self.action_names
        link = links.lookup(cfg.link)
        if link is not None and tuple(link.action_names) != names:
            fitting = []
            for name in list_robots():
                try:
                    if feature_names(action_layout(load_robot(name))) == link.action_names:
                        fitting.append(name)
                except HandPackageNotFoundError:
                    continue  # a hand whose model package is not installed here cannot be driven here
            raise ActionFeaturesMismatchError(link.robot, link.action_names, names, fitting)
        if cfg.agent is not None and link is None:
            raise TeleopError(
                f"agent {cfg.agent} needs the robot's state; valid: --robot.type=dexshare_sim in the same process "
                f"(link {cfg.link!r}), or no --teleop.agent"
            )
        self.agent, blender, self.ratio = self._blender(link)
        retargeter = load_retargeter(robot, cfg.method, R_world_ref=FRONT_CAMERA,
                                     translation_scale=cfg.translation_scale)  # fmt: skip
        from dexshare.cli.teleop import _Primed
        from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator

        estimator = MediaPipeHandEstimator(cfg.source, model_path=cfg.model, mirrored_input=cfg.mirrored)
        try:
            self._primed = _Primed(estimator)  # opens the camera / decodes frame 0 now (VideoSourceError)
        except BaseException:
            estimator.close()
            raise
        control_hz = link.control_hz if link is not None else float(cfg.fps)
        self._link = link
        self._episode = 0 if link is None else link.episode
        self._stream = HandActionStream(
            self._primed,
            RetargetPipeline(retargeter),
            blender=blender,
            ratio=self.ratio,
            initial_tail=None if link is None else link.initial_tail,
            config=StreamConfig(control_hz=control_hz, gamma_rate=cfg.gamma_rate),
        )
        if cfg.keys:
            from dexshare.teleop.control import StdinCommands

            StdinCommands(self.ratio).start()

    def _blender(self, link: Any) -> tuple[Any, Any, Any]:
        """(agent, blender, LiveRatio); the agent checked against the linked robot's task."""
        from types import SimpleNamespace

        from dexshare.cli.teleop import build_blender
        from dexshare.errors import AgentTaskMismatchError

        cfg = self.config
        if link is None:
            task = SimpleNamespace(name="(none)", obs_size=0, action_size=len(self.action_names))
            return build_blender(None, cfg.gamma, task)  # γ > 0 without an agent: AgentRequiredError
        task = SimpleNamespace(name=link.task, obs_size=link.state_size, action_size=len(link.action_names))
        if cfg.agent is not None:
            from dexshare.agents import load_agent

            agent = load_agent(Path(cfg.agent))
            dims = (agent.state_dim, agent.action_dim)
            if dims != (task.obs_size, task.action_size):
                fitting = [n for n, d in _task_sizes().items() if d == dims]
                raise AgentTaskMismatchError(cfg.agent, link.task, dims, (task.obs_size, task.action_size), fitting)
        return build_blender(None if cfg.agent is None else Path(cfg.agent), cfg.gamma, task)

    # ------------------------------------------------------------------------------------------ actions
    def get_action(self) -> DexshareAction:
        """The next frame's action under the robot's feature names (see the module docstring)."""
        if self._stream is None:
            from dexshare.errors import TeleopError

            raise TeleopError(f"{self}: call connect() before get_action()")
        state = None
        if self._link is not None:
            if self._link.episode != self._episode:  # the robot started a new episode: fresh agent history
                self._episode = self._link.episode
                self._stream.blender.reset()
                self.ratio.reset()
            state = self._link.latest_state()
        st = self._stream.step(state)
        info = {"frame": st.frame, "detected": st.detected, "held": st.held, "gamma": st.gamma,
                "gamma_requested": st.gamma_requested, **st.info}  # fmt: skip
        self.last_info = info
        c = self.counts
        c["actions"] += 1
        c["held"] += int(st.held)
        c["shared"] += int(st.gamma > 0)
        c["gamma_max"] = max(c["gamma_max"], st.gamma)
        return DexshareAction(zip(self.action_names, (float(x) for x in st.action), strict=True), info)

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """No feedback is used."""

    def disconnect(self) -> None:
        """Stop the estimation thread and release the source."""
        c = self.counts
        log.info("dexshare_hand: %d actions, %d held, %d shared (effective gamma up to %.3f)",
                 c["actions"], c["held"], c["shared"], c["gamma_max"])  # fmt: skip
        if self._stream is not None:
            self._stream.close()
            self._stream = None
        if self._primed is not None:
            self._primed.close()
            self._primed = None
