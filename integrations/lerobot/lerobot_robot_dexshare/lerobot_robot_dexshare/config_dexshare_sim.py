"""``DexshareSimConfig``: the options of the simulated robot, registered as LeRobot robot type ``dexshare_sim``."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig


@RobotConfig.register_subclass("dexshare_sim")
@dataclass(kw_only=True)
class DexshareSimConfig(RobotConfig):
    """A dexshare simulated task driven as a robot.

    Attributes:
        task: the task's registry name (``dexshare tasks``).
        fps: the control rate [Hz]: one ``send_action`` is one control step (``--dataset.fps``).
        camera_names: scene cameras rendered into every observation (``front``, ``side``, ``top``).
        width, height: rendered image size [px].
        seed: episode ``i`` is reset with seed ``seed + i``.
        episode_time_s, reset_time_s: the recorder's episode and reset times [s]; ``None`` reads
            ``--dataset.episode_time_s`` / ``--dataset.reset_time_s`` from ``lerobot-record``'s command line
            (else lerobot's defaults). The task resets at the start of the reset time (or of the next episode
            when it is 0), and ignores actions during the reset time.
        hold_on_success: once the task succeeds, ignore actions until the episode ends (the rest of the episode
            records the solved state).
        link: the name this robot publishes its task and state under for a dexshare teleoperator in the
            same process (:mod:`dexshare.teleop.link`).

    """

    task: str = "hand_pick_place"
    fps: int = 30
    camera_names: list[str] = field(default_factory=lambda: ["front"])
    width: int = 96
    height: int = 72
    seed: int = 0
    episode_time_s: float | None = None
    reset_time_s: float | None = None
    hold_on_success: bool = True
    link: str = "dexshare"

    def __post_init__(self) -> None:
        """An unknown task raises ``UnknownTaskError`` (listing the tasks) here, before any robot is built."""
        super().__post_init__()
        from dexshare.errors import UnknownTaskError
        from dexshare.sim import list_tasks

        if self.task not in list_tasks():
            raise UnknownTaskError(self.task, list_tasks())
