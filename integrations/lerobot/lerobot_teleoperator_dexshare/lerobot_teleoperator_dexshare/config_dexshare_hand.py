"""``DexshareHandConfig``: the hand teleoperator's options, registered as LeRobot teleoperator ``dexshare_hand``."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("dexshare_hand")
@dataclass(kw_only=True)
class DexshareHandConfig(TeleoperatorConfig):
    """Hand keypoints from a camera, a video or a folder of images, retargeted onto a robot.

    Attributes:
        source: a camera index (``0``), a video file or a folder of images.
        robot: the robot to retarget to: a registry name (``dexshare robots``) or a ``robot.yaml`` path.
        method: the retargeting method (``None``: the robot kind's default).
        model: the ``hand_landmarker.task`` bundle (``None``: the usual lookup, ``dexshare models path``).
        mirrored: the frames are mirror images (a selfie-view camera stream).
        translation_scale: robot metres per human metre of wrist motion.
        agent: a dexshare agent checkpoint folder (``Agent.save``) sharing control, or ``None``.
        gamma: the agent's share: a number in [0, 1] or ``auto`` (adaptive); above 0 needs ``agent``.
        keys: read γ commands from stdin while running (as ``dexshare teleop``: a number, ``+``, ``-``,
            ``auto``, ``h``).
        gamma_rate: the largest change of the effective γ per second (entering or leaving shared control).
        fps: the control rate [Hz] without a dexshare simulated robot (with one, the robot's).
        link: the name of the dexshare simulated robot's link in this process (its task and state).

    """

    source: str = "0"
    robot: str = "allegro_right"
    method: str | None = None
    model: str | None = None
    mirrored: bool = False
    translation_scale: float = 1.0
    agent: str | None = None
    gamma: str = "0"
    keys: bool = False
    gamma_rate: float = 2.0
    fps: float = 30.0
    link: str = "dexshare"
