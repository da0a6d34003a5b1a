"""The simulated operator's skill: the human failure modes of teleoperation, one parameter each.

A :class:`SkillLevel` holds one number per failure mode that makes people fail at teleoperation, on top of the
camera's vision noise (calibrated from a real video, :mod:`dexshare.hand.calibration`) and of the embodiment
mismatch (the human hand retargeted to the robot's, always present). :class:`FailureModes` is their
per-episode random state, stepped by :class:`~dexshare.operators.human.SimulatedHuman`.

Skill levels by name: ``expert`` is fixed (:data:`EXPERT`); ``typical`` is :func:`at_severity` of the
severity fitted per task to the measured unassisted human baseline (``dexshare calibrate operator``,
:mod:`dexshare.operators.calibration`); ``novice`` is :data:`NOVICE_FACTOR` x that severity with a slower
reaction, so the three bracket each other. :func:`calibrated_severity` reads the fitted severity from
:data:`CALIBRATION_PATH`, for :func:`~dexshare.operators.human.resolve_skill`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError, OperatorNotCalibratedError

__all__ = [
    "CALIBRATION_PATH",
    "EXPERT",
    "LAPSE_S",
    "MAX_SEVERITY",
    "NOVICE_FACTOR",
    "REACTION_TIME_S",
    "RELEASE_OPEN_S",
    "TRACKER_DRIFT_RAD_PER_M",
    "TRACKER_DRIFT_TAU_S",
    "UNIT",
    "VIEW_DIR_WORLD",
    "FailureModes",
    "SkillLevel",
    "at_severity",
    "calibrated_severity",
]

#: Correlation time [s] of the tracker drift. A modelling choice: "slow" against the 20 Hz frame-to-frame
#: jitter (which the video calibration measures and is white), of the order of a reach (1-3 s).
TRACKER_DRIFT_TAU_S = 2.0
#: Orientation drift [rad] per metre of position drift (1 cm <-> 0.02 rad, about 1.1 deg): a modelling choice,
#: of the ratio of the wrist's rotation to translation jitter measured on the video (0.01-0.025 rad against
#: 0.5-3.7 mm).
TRACKER_DRIFT_RAD_PER_M = 2.0
#: Unit vector (world) of the operator's line of sight onto the robot's scene: from the front, 45 deg down. A
#: modelling choice; depth misjudgement acts along it.
VIEW_DIR_WORLD = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)
#: How long [s] an early release keeps the hand open before the operator sees the object is not where it
#: should be and goes on (a modelling choice: about two visual reaction times).
RELEASE_OPEN_S = 0.5
#: Duration [s] of a lapse of attention: the psychomotor vigilance test counts a response slower than 500 ms
#: as a lapse (Dinges & Powell 1985, Behav. Res. Methods Instrum. Comput. 17:652-655; Basner & Dinges 2011,
#: Sleep 34:581-591).
LAPSE_S = 0.5
#: Simple visual reaction time [s] of a typical adult, 200-250 ms (e.g. Woods et al. 2015, "Factors influencing
#: the latency of simple reaction time", Front. Hum. Neurosci. 9:131).
REACTION_TIME_S = 0.25
#: ``novice``'s severity as a multiple of ``typical``'s (a modelling choice: a clearly less skilled operator).
NOVICE_FACTOR = 1.5
#: Upper end of the severity range that :func:`at_severity` accepts (every parameter stays valid below it).
MAX_SEVERITY = 8.0


def _nonneg(name: str, value: Any, what: str, upper: float | None = None) -> None:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and bool(np.isfinite(value)) and value >= 0
    if ok and upper is not None:
        ok = value <= upper
    if not ok:
        raise InvalidFieldError(name, value, what)


@dataclass(frozen=True)
class SkillLevel:
    """One parameter per human failure mode (all 0: a perfect operator behind the camera's noise).

    Attributes:
        name: label reported in ``info["skill"]``.
        reaction_time_s: visuomotor delay [s] between seeing the scene and the hand carrying out the decision
            (rounded to control steps); the operator's internal model accounts for its own motions in flight.
            Source: simple visual reaction time, 200-250 ms (:data:`REACTION_TIME_S`). It is also the *late
            reaction to a slip*: without haptic feedback a slip is seen, not felt, so the operator reacts to it
            after this visual delay instead of the 60-80 ms of the tactile grip reflex (Johansson & Westling
            1984, Exp. Brain Res. 56:550-564).
        tracker_drift_m: hand-pose estimation error beyond frame-to-frame jitter: the stationary standard
            deviation [m] per camera axis of a slow Ornstein-Uhlenbeck error of the tracked wrist pose
            (correlation time :data:`TRACKER_DRIFT_TAU_S`, orientation :data:`TRACKER_DRIFT_RAD_PER_M` x it). The
            robot follows the estimate; the operator sees the robot, not the estimate. Its size is a modelling
            choice, fitted by the calibration: the video calibration measures only the tracker's frame-to-frame
            jitter, a high-pass measure that does not see slow error.
        depth_error: monocular depth misjudgement: standard deviation of a per-episode relative error ``e`` of
            how far apart the operator sees its robot's wrist and each tracked object along its line of sight
            (:data:`VIEW_DIR_WORLD`): the seen separation along it is ``(1 + e)`` times the true one. Source:
            egocentric distances judged on displays are off by tens of percent (about 26 % underestimation on
            average in virtual environments; Renner, Velichkovsky & Helmert 2013, ACM Comput. Surv. 46(2):23).
            The spread is a modelling choice, fitted by the calibration.
        closure_error: no haptic feedback, grasp closure misjudged: at each grasp (the intent's closure
            crossing 0.5 upwards) the operator closes only ``1 - u`` of the way, ``u = closure_error |N(0, 1)|``
            clipped to [0, 1] (it cannot feel a weak grasp; Okamura 2004, "Methods for haptic feedback in
            teleoperated robot-assisted surgery", Industrial Robot 31(6):499-508). Size: modelling choice.
        release_rate_hz: no haptic feedback, early release: hazard [1/s] of opening the hand while the intent
            holds a grasp; the hand then stays open :data:`RELEASE_OPEN_S`, after which the operator goes on from
            the scene it sees (re-grasps). Size: modelling choice, fitted by the calibration.
        lapse_rate_hz: lapses of attention: hazard [1/s] of a lapse of :data:`LAPSE_S`, during which the
            operator makes no new decision (the hand holds still, the fingers keep their pose). Source of the
            duration: the vigilance literature (:data:`LAPSE_S`); the rate is a modelling choice.

    """

    name: str = "custom"
    reaction_time_s: float = 0.0
    tracker_drift_m: float = 0.0
    depth_error: float = 0.0
    closure_error: float = 0.0
    release_rate_hz: float = 0.0
    lapse_rate_hz: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidFieldError("name", self.name, "a non-empty string")
        _nonneg("reaction_time_s", self.reaction_time_s, "a delay in [0, 2] s", 2.0)
        _nonneg("tracker_drift_m", self.tracker_drift_m, "a standard deviation in [0, 0.2] m", 0.2)
        _nonneg("depth_error", self.depth_error, "a relative standard deviation in [0, 1]", 1.0)
        _nonneg("closure_error", self.closure_error, "a closure fraction in [0, 1]", 1.0)
        _nonneg("release_rate_hz", self.release_rate_hz, "a rate in [0, 10] 1/s", 10.0)
        _nonneg("lapse_rate_hz", self.lapse_rate_hz, "a rate in [0, 10] 1/s", 10.0)

    def reaction_steps(self, control_hz: float) -> int:
        """The reaction time in whole control steps at ``control_hz``."""
        return round(self.reaction_time_s * control_hz)


#: The failure-mode parameters at severity 1 (:func:`at_severity` scales them); the reaction time is not scaled.
UNIT = SkillLevel(
    "unit",
    reaction_time_s=REACTION_TIME_S,
    tracker_drift_m=0.01,
    depth_error=0.1,
    closure_error=0.1,
    release_rate_hz=0.05,
    lapse_rate_hz=0.05,
)
_SCALED = ("tracker_drift_m", "depth_error", "closure_error", "release_rate_hz", "lapse_rate_hz")


def at_severity(severity: float, name: str = "custom", reaction_time_s: float = REACTION_TIME_S) -> SkillLevel:
    """The skill level whose failure-mode parameters are ``severity`` x :data:`UNIT`'s, in [0, MAX_SEVERITY]."""
    _nonneg("severity", severity, f"a severity in [0, {MAX_SEVERITY:g}]", MAX_SEVERITY)
    values = {k: float(severity) * getattr(UNIT, k) for k in _SCALED}
    return replace(UNIT, name=name, reaction_time_s=reaction_time_s, **values)


#: No failure mode and no reaction time: the scripted expert's own decisions, carried out by the operator's hand
#: (what is left is the teleoperation path itself: camera, canonical frame, retargeting).
PERFECT = SkillLevel("perfect")

#: A trained operator: a quicker reaction (150 ms) and a tenth of the unit failure rates (a modelling choice).
EXPERT = at_severity(0.1, "expert", reaction_time_s=0.15)


class FailureModes:
    """The per-episode random state of a :class:`SkillLevel`'s failure modes at ``control_hz``.

    Attributes (after :meth:`reset`): ``drift_p`` (3,) [m] and ``drift_r`` (3,) [rad] the tracker drift (camera
    axes); ``depth_e`` the episode's relative depth error; ``lapse_left`` / ``release_left`` the steps left in a
    lapse / an early release; ``closure_u`` the closure shortfall of the current grasp.
    """

    def __init__(self, skill: SkillLevel, control_hz: float) -> None:
        self.skill = skill
        self.dt = 1.0 / float(control_hz)
        self.rho = float(np.exp(-self.dt / TRACKER_DRIFT_TAU_S))
        self.p_release = 1.0 - float(np.exp(-skill.release_rate_hz * self.dt))
        self.p_lapse = 1.0 - float(np.exp(-skill.lapse_rate_hz * self.dt))
        self.release_steps = max(1, round(RELEASE_OPEN_S / self.dt))
        self.lapse_steps = max(1, round(LAPSE_S / self.dt))

    def reset(self, rng: np.random.Generator) -> None:
        """New episode: drift from its stationary distribution, a new depth error, no lapse, no grasp."""
        sk = self.skill
        self.rng = rng
        self.drift_p = rng.normal(0.0, 1.0, 3) * sk.tracker_drift_m  # stationary start
        self.drift_r = rng.normal(0.0, 1.0, 3) * sk.tracker_drift_m * TRACKER_DRIFT_RAD_PER_M
        self.depth_e = float(rng.normal(0.0, 1.0)) * sk.depth_error
        self.lapse_left = 0
        self.release_left = 0
        self.closure_u = 0.0
        self.grasping = False

    def step_drift(self) -> None:
        """Advance the tracker drift by one control step (an exact OU discretisation)."""
        sk, rng = self.skill, self.rng
        kick = np.sqrt(1.0 - self.rho * self.rho)
        self.drift_p = self.rho * self.drift_p + kick * sk.tracker_drift_m * rng.normal(0.0, 1.0, 3)
        sd_r = sk.tracker_drift_m * TRACKER_DRIFT_RAD_PER_M
        self.drift_r = self.rho * self.drift_r + kick * sd_r * rng.normal(0.0, 1.0, 3)

    def attending(self) -> bool:
        """Whether the operator decides this step (False during a lapse of attention); draws a new lapse."""
        draw = float(self.rng.random())  # drawn every step: the stream does not depend on the outcome
        if self.lapse_left > 0:
            self.lapse_left -= 1
            return False
        if draw < self.p_lapse:
            self.lapse_left = self.lapse_steps - 1
            return False
        return True

    def grip(self, closure: float) -> tuple[float, bool]:
        """The closure [0, 1] the operator's hand makes for an intended ``closure``, and whether it let go early.

        A grasp starts when the intended closure crosses 0.5 upwards (a new shortfall ``u`` is drawn); while the
        intent holds it, an early release opens the hand (closure 0) for :data:`RELEASE_OPEN_S`.
        """
        sk, rng = self.skill, self.rng
        u_draw, r_draw = abs(float(rng.normal())), float(rng.random())
        holding = closure > 0.5
        if holding and not self.grasping:
            self.closure_u = min(1.0, sk.closure_error * u_draw)
        self.grasping = holding
        if not holding:
            self.release_left = 0
            return closure, False
        if self.release_left > 0:
            self.release_left -= 1
            return 0.0, True
        if r_draw < self.p_release:
            self.release_left = self.release_steps - 1
            return 0.0, True
        return closure * (1.0 - self.closure_u), False


#: The committed calibration file (``dexshare calibrate operator --write``, :mod:`dexshare.operators.calibration`).
CALIBRATION_PATH = Path(__file__).with_name("operator_calibration.json")


def calibrated_severity(task_name: str, path: Path | None = None) -> float:
    """The fitted severity of ``task_name`` (:class:`OperatorNotCalibratedError` if the file lacks it)."""
    src = CALIBRATION_PATH if path is None else Path(path)
    tasks: Mapping[str, Any] = json.loads(src.read_text())["tasks"] if src.exists() else {}
    if task_name not in tasks:
        raise OperatorNotCalibratedError(task_name, str(src), sorted(tasks))
    return float(tasks[task_name]["severity"])
