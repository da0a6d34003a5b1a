"""Vision-noise calibration: measure a real hand tracker on a real video, as a :class:`VisionNoise`.

``dexshare calibrate --video ../shared/data/human_hand_video.mp4 --json`` runs the SDK's
:class:`~dexshare.hand.mediapipe_estimator.MediaPipeHandEstimator` over every frame and measures:

- **dropout rate** (``dropout_prob``): the fraction of frames without a hand (MediaPipe's thresholds at their
  defaults); the mean length of the runs of lost frames is reported too (``VisionNoise`` draws dropouts
  independently per frame).
- **jitter** (``jitter_m``): the high-frequency residual of MediaPipe's *world landmarks* (the metric hand
  shape, hand-centred: each frame's centroid removed) after removing the smooth motion with a centred
  Savitzky-Golay fit (``window`` frames, polynomial order 2) on every coordinate of every keypoint, over each
  run of consecutive detected frames. For white noise of standard deviation σ the residual's standard deviation
  is ``σ sqrt(1 - h0)`` (``h0`` the filter's centre tap), so the residual's is divided by ``sqrt(1 - h0)``, and
  by ``sqrt(20 / 21)`` for the centroid removed (so that independent per-keypoint noise of σ measures σ, which is
  what ``VisionNoise.jitter_m`` adds).
  Any real motion faster than the fit also lands in the residual, so this is an upper bound of the
  per-frame noise; MediaPipe's own temporal tracking makes part of its error slow, which a high-pass measure
  does not see. The residuals at other windows are reported (``jitter_by_window_m``) to show the sensitivity.
- **depth error** (``depth_bias_m``): monocular depth is inferred from the hand's apparent size, so the relative
  frame-to-frame variation of the hand's measured size (the sum of its 20 bone lengths, which a real hand
  keeps constant) is a relative depth error; ``depth_bias_m`` is that relative standard deviation times the
  estimator's median depth on the video. ``VisionNoise`` applies it as a constant offset along the camera z,
  which cancels in the wrist *deltas* the SDK turns into actions (only the wrist-frame fit sees it).
- **lag** (``lag_frames``, at the control rate): the mean time spent in MediaPipe per frame on this machine's
  one core, plus half a video frame interval (a frame waits on average half an interval for the next control
  tick), in control steps (rounded): ``round((detect_s + 0.5 / fps) * control_hz)``. Camera exposure and
  transfer latency are not measurable from a file and are not included.

- **wrist-frame jitter** (``wrist_rot_jitter_rad`` per wrist axis, ``wrist_rot_jitter_camera_rad`` per camera
  axis, ``wrist_pos_jitter_m`` per camera axis): the canonical wrist frame as the SDK fits it
  (``fit_wrist_frame``, i.e. ``HandKeypoints.to_wrist``) on the estimator's camera-frame keypoints, its
  rotation's residual from a Savitzky-Golay fit of the rotation vectors (see :func:`_frame_jitter`).
- **the noise's structure** (:func:`fit_vision_noise`): independent per-keypoint noise turns the fitted frame
  about its z far more than MediaPipe's jitter does (the frame's roll comes from the short index-middle MCP
  line), so an i.i.d. model that reproduces the keypoint jitter overstates the wrist roll (the measured jitter
  is in ``calibration.json``, ``measured``). MediaPipe's error is largely common to the hand; ``VisionNoise`` models
  it as independent noise on every keypoint (``jitter_m``), further independent noise on the keypoints that do
  not define the wrist frame (``finger_jitter_m``), a rigid rotation of the hand about its wrist
  (``rigid_rot_rad``) and a rigid translation (``rigid_pos_m``, the camera-frame wrist jitter: the translation
  is fitted by reprojection, so its depth component is much noisier than the shape), fitted so that the
  keypoint, wrist-rotation and wrist-position measures are reproduced on the ``human_hand`` model.

The committed result is ``dexshare/hand/calibration.json`` (:data:`CALIBRATION_PATH`, written by ``dexshare
calibrate ... --write``); :func:`calibrated_noise` reads it (``SimulatedHuman(noise="calibrated")``). The lag
depends on the machine that ran the command; the other figures on the video, the model and mediapipe's version,
and slightly on the CPU (MediaPipe's XNNPACK kernels).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.errors import CalibrationError, InvalidFieldError
from dexshare.extras import require
from dexshare.hand.estimator import HandFrame
from dexshare.hand.synthetic import FINGER_ONLY, VisionNoise

__all__ = [
    "CALIBRATION_PATH",
    "Calibration",
    "calibrate_video",
    "calibrated_noise",
    "load_calibration",
    "measure_frames",
]

#: The committed calibration (written by ``dexshare calibrate --video ... --write``).
CALIBRATION_PATH = Path(__file__).with_name("calibration.json")
#: Bones of the hand (keypoint index pairs): wrist to each finger base, then along each finger.
BONES = (
    (0, 1), (1, 2), (2, 3), (3, 4), (0, 5), (5, 6), (6, 7), (7, 8), (0, 9), (9, 10), (10, 11), (11, 12),
    (0, 13), (13, 14), (14, 15), (15, 16), (0, 17), (17, 18), (18, 19), (19, 20),
)  # fmt: skip
WINDOWS = (5, 7, 9, 15)


@dataclass(frozen=True)
class Calibration:
    """A measured vision-noise calibration.

    Attributes:
        noise: the :class:`VisionNoise` (``lag_frames`` at ``control_hz``).
        control_hz: the control rate the lag was converted to [Hz].
        lag_s: the lag [s] before conversion.
        measured: every figure measured (frames, detections, jitter by window, wrist translation jitter, hand
            size variation, depth, detect time, dropout runs).
        source: what was measured (video name, size, sha256, frames, fps; mediapipe version).
        method: the measurement settings (window, polynomial order, formulae).

    """

    noise: VisionNoise
    control_hz: float
    lag_s: float
    measured: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)
    method: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the layout of ``calibration.json``)."""
        return {
            "vision_noise": asdict(self.noise),
            "control_hz": self.control_hz,
            "lag_s": self.lag_s,
            "measured": self.measured,
            "source": self.source,
            "method": self.method,
        }


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of the runs of True in a boolean array."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _jitter(shapes: np.ndarray, detected: np.ndarray, window: int, order: int = 2) -> tuple[float, int]:
    """White-noise-equivalent standard deviation [m] of the Savitzky-Golay residual, and the samples used."""
    from scipy.signal import savgol_coeffs, savgol_filter

    h0 = float(savgol_coeffs(window, order)[window // 2])
    res = []
    for a, b in _runs(detected):
        if b - a < window:
            continue
        seg = shapes[a:b]
        r = seg - savgol_filter(seg, window, order, axis=0, mode="interp")
        res.append(r[window // 2 : len(r) - window // 2].reshape(-1))  # centred fits only
    if not res:
        return float("nan"), 0
    all_res = np.concatenate(res)
    return float(np.std(all_res) / np.sqrt(1.0 - h0)), int(all_res.size)


def _frame_jitter(
    Rs: np.ndarray, ts: np.ndarray, detected: np.ndarray, window: int, order: int = 2
) -> tuple[list[float], list[float], list[float], int]:
    """White-noise-equivalent per-axis jitter of a stream of frames (the canonical wrist frame).

    Over each run of detected frames, the rotations relative to the run's middle frame, ``R_t R_ref^T``, are
    taken as rotation vectors and smoothed by a centred Savitzky-Golay fit; the residual rotation of each
    frame from its smoothed rotation ``R_s`` is ``log(R_s^T R_t)`` (wrist-frame axes) and ``log(R_t R_s^T)``
    (reference-frame axes, i.e. the camera's). Translations are smoothed the same way (reference-frame axes).
    Each residual standard deviation is divided by ``sqrt(1 - h0)`` like :func:`_jitter`.

    Returns:
        (rotation jitter in wrist axes [rad], rotation jitter in reference axes [rad], translation jitter in
        reference axes [m], frames used).

    """
    from scipy.signal import savgol_coeffs, savgol_filter
    from scipy.spatial.transform import Rotation

    h0 = float(savgol_coeffs(window, order)[window // 2])
    local, ref, pos = [], [], []
    for a, b in _runs(detected):
        if b - a < window:
            continue
        R = Rs[a:b]
        R_ref = R[(b - a) // 2]
        rv = Rotation.from_matrix(R @ R_ref.T).as_rotvec()
        R_s = Rotation.from_rotvec(savgol_filter(rv, window, order, axis=0, mode="interp")).as_matrix() @ R_ref
        keep = slice(window // 2, (b - a) - window // 2)  # centred fits only
        R_t, R_s = R[keep], R_s[keep]
        local.append(Rotation.from_matrix(np.transpose(R_s, (0, 2, 1)) @ R_t).as_rotvec())
        ref.append(Rotation.from_matrix(R_t @ np.transpose(R_s, (0, 2, 1))).as_rotvec())
        t = ts[a:b]
        pos.append((t - savgol_filter(t, window, order, axis=0, mode="interp"))[keep])
    if not local:
        nan = [float("nan")] * 3
        return nan, nan, nan, 0
    scale = 1.0 / np.sqrt(1.0 - h0)

    def std(parts: list[np.ndarray]) -> list[float]:
        return [float(v * scale) for v in np.std(np.concatenate(parts), axis=0)]

    return std(local), std(ref), std(pos), int(sum(len(x) for x in local))


def _noise_coefficients() -> tuple[np.ndarray, np.ndarray]:
    """How :class:`VisionNoise`'s jitter shows in the measures, on the ``human_hand`` model (linearised).

    Returns ``(b, c)``: ``b[k]`` the keypoint-jitter measure's variance per unit variance of a rigid rotation about
    wrist axis k (mean over the open, pinch and power poses), ``c[k]`` the wrist-frame rotation variance about
    axis k per unit variance of independent keypoint noise (the Jacobian of ``fit_wrist_frame``).
    """
    from scipy.spatial.transform import Rotation

    from dexshare.hand.keypoints import fit_wrist_frame
    from dexshare.hand.synthetic import POSE_NAMES, SyntheticHand, pose_q

    hand = SyntheticHand("right")
    b = np.zeros(3)
    for name in POSE_NAMES:
        P = hand.clean_keypoints(pose_q(name)).positions
        C = P - P.mean(axis=0)
        b += np.array([np.sum(np.cross(np.eye(3)[k], C) ** 2) for k in range(3)]) / 63.0 / (20.0 / 21.0)
    b /= len(POSE_NAMES)
    P = hand.clean_keypoints(pose_q("open")).positions
    R0 = fit_wrist_frame(P)[0][:3, :3]
    eps = 1e-6
    J = np.zeros((3, 63))
    for j in range(63):
        Q = P.copy().reshape(-1)
        Q[j] += eps
        R = fit_wrist_frame(Q.reshape(21, 3))[0][:3, :3]
        J[:, j] = Rotation.from_matrix(R0.T @ R).as_rotvec() / eps
    return b, np.sum(J**2, axis=1)


def fit_vision_noise(
    jitter_m: float, rot_jitter_rad: Iterable[float], pos_jitter_m: Iterable[float]
) -> tuple[float, float, tuple[float, float, float], tuple[float, float, float], dict[str, Any]]:
    """Split measured jitter into :class:`VisionNoise`'s independent and rigid (common) parts.

    Model (variances add, small angles): keypoint measure ``K = s_i^2 + sum_k b_k s_r,k^2``; wrist-frame rotation
    per axis ``V_k = c_k s_i^2 + s_r,k^2``; wrist position per camera axis ``P_k = s_i^2 + s_t,k^2`` (the rigid
    rotation is about the wrist), ``b, c`` from the ``human_hand`` model (:func:`_noise_coefficients`). ``s_i``
    and ``s_r`` solve the four equations K, V (non-negative least squares, each relative to its target);
    ``s_t,k = sqrt(max(P_k - s_i^2, 0))``.

    Returns:
        ``(jitter_m, rigid_rot_rad, rigid_pos_m, info)``, info with the coefficients and the predicted measures.

    """
    from scipy.optimize import nnls

    rot = np.asarray(list(rot_jitter_rad), dtype=float)
    pos = np.asarray(list(pos_jitter_m), dtype=float)
    values = np.concatenate([[jitter_m], rot, pos])
    if rot.shape != (3,) or pos.shape != (3,) or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise InvalidFieldError("jitter", values.tolist(), "finite measures >= 0: one keypoint, 3 rotation, 3 position")
    b, c = _noise_coefficients()
    nf = len(FINGER_ONLY) / 21.0  # the measure's variance per unit variance of noise on those keypoints only
    A = np.zeros((4, 5))
    A[0] = [1.0, *b, nf]
    A[1:, 0] = c
    A[1:, 1:4] = np.eye(3)
    target = np.concatenate([[jitter_m**2], rot**2])
    w = 1.0 / np.maximum(target, 1e-18)
    x, _ = nnls(A * w[:, None], target * w)
    s_i, s_f = float(np.sqrt(x[0])), float(np.sqrt(x[4]))
    s_r = np.sqrt(x[1:4])
    s_t = np.sqrt(np.maximum(pos**2 - x[0], 0.0))
    pred = A @ x
    info = {
        "b_rot_to_keypoint": [round(float(v), 8) for v in b],
        "c_keypoint_to_rot": [round(float(v), 2) for v in c],
        "predicted_jitter_m": round(float(np.sqrt(pred[0])), 6),
        "predicted_wrist_rot_jitter_rad": [round(float(v), 6) for v in np.sqrt(pred[1:])],
        "predicted_wrist_pos_jitter_m": [round(float(v), 6) for v in np.sqrt(x[0] + s_t**2)],
    }
    rr = (round(float(s_r[0]), 6), round(float(s_r[1]), 6), round(float(s_r[2]), 6))
    tt = (round(float(s_t[0]), 6), round(float(s_t[1]), 6), round(float(s_t[2]), 6))
    return round(s_i, 6), round(s_f, 6), rr, tt, info


def measure_frames(
    frames: Iterable[HandFrame],
    fps: float,
    *,
    window: int = 5,
    control_hz: float = 20.0,
    detect_s_per_frame: float | None = None,
) -> Calibration:
    """Measure a stream of estimator frames (see the module docstring).

    Args:
        frames: the estimator's frames in order (``keypoints=None`` where no hand was found); camera-frame
            keypoints whose ``positions - centroid`` is the estimator's metric hand shape.
        fps: the stream's frame rate [Hz].
        window: Savitzky-Golay window [frames] of the jitter measure (odd, >= 5).
        control_hz: control rate [Hz] the lag is converted to.
        detect_s_per_frame: mean estimator time per frame [s]; ``None``: lag_frames = 0 and lag_s = the half
            frame interval only (said in ``measured["lag_note"]``).

    Raises:
        CalibrationError: too few detected frames to fit ``window``.
        InvalidFieldError: a setting out of range.

    """
    if isinstance(window, bool) or not isinstance(window, int) or window < 5 or window % 2 == 0:
        raise InvalidFieldError("window", window, "an odd number of frames >= 5")
    for name, value in (("fps", fps), ("control_hz", control_hz)):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise InvalidFieldError(name, value, "a positive rate [Hz]")
    from dexshare.hand.keypoints import fit_wrist_frame

    shapes, wrists, depths, sizes, detected = [], [], [], [], []
    rots = []
    for frame in frames:
        kp = frame.keypoints
        detected.append(kp is not None)
        if kp is None:
            shapes.append(np.full((21, 3), np.nan))
            wrists.append(np.full(3, np.nan))
            sizes.append(np.nan)
            rots.append(np.eye(3))
            continue
        p = np.asarray(kp.positions, dtype=float)
        rots.append(fit_wrist_frame(p, kp.side)[0][:3, :3])  # the SDK's canonical wrist frame (to_wrist)
        shapes.append(p - p.mean(axis=0))
        wrists.append(p[0].copy())
        sizes.append(float(sum(np.linalg.norm(p[i] - p[j]) for i, j in BONES)))
        depth = kp.info.get("depth_m")
        if depth is not None:
            depths.append(float(depth))
    det = np.array(detected, dtype=bool)
    n, n_det = len(det), int(det.sum())
    if n_det < window:
        raise CalibrationError(
            f"only {n_det} of {n} frames have a hand; the jitter measure needs at least window={window} "
            "consecutive detected frames (valid input: a video in which the hand is visible)"
        )
    S, W, L = np.array(shapes), np.array(wrists), np.array(sizes)
    # removing each frame's centroid removes 1/21 of independent per-keypoint noise's variance: undo that
    centroid = float(np.sqrt(1.0 - 1.0 / 21.0))
    jitter, samples = _jitter(S.reshape(n, 63), det, window)
    jitter /= centroid
    by_window = {str(w): round(_jitter(S.reshape(n, 63), det, w)[0] / centroid, 6) for w in WINDOWS if w <= n_det}
    wrist_jitter = [round(_jitter(W[:, [k]], det, window)[0], 6) for k in range(3)]
    rot_local, rot_ref, pos_jitter, frame_samples = _frame_jitter(np.array(rots), W, det, window)
    size_rel = L / np.median(L[det])  # NaN where no hand
    # relative size variation as a high-pass residual too (slow changes are the hand turning, not noise)
    size_jitter, _ = _jitter(size_rel[:, None], det, window)
    depth_median = float(np.median(depths)) if depths else float("nan")
    depth_bias = size_jitter * depth_median if depths and np.isfinite(size_jitter) else 0.0
    lost_runs = [b - a for a, b in _runs(~det)]
    half_frame = 0.5 / float(fps)
    lag_s = half_frame + (detect_s_per_frame or 0.0)
    if np.all(np.isfinite([jitter, *rot_local, *pos_jitter])):
        s_i, s_f, s_r, s_t, fit = fit_vision_noise(jitter, rot_local, pos_jitter)
    else:  # no run of detected frames long enough for the window
        s_i, s_f, s_r, s_t = round(jitter, 6), 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        fit = {"note": "no run of consecutive detected frames as long as the window: independent jitter only"}
    noise = VisionNoise(
        jitter_m=s_i,
        dropout_prob=round(1.0 - n_det / n, 6),
        depth_bias_m=round(float(depth_bias), 6),
        lag_frames=round(lag_s * control_hz) if detect_s_per_frame is not None else 0,
        finger_jitter_m=s_f,
        rigid_rot_rad=s_r,
        rigid_pos_m=s_t,
    )
    measured: dict[str, Any] = {
        "frames": n,
        "detected": n_det,
        "dropout_runs": len(lost_runs),
        "dropout_run_mean_frames": round(float(np.mean(lost_runs)), 3) if lost_runs else 0.0,
        "jitter_m": round(jitter, 6),
        "jitter_samples": samples,
        "jitter_by_window_m": by_window,
        "wrist_translation_jitter_m": wrist_jitter,
        "wrist_rot_jitter_rad": [round(v, 6) for v in rot_local],
        "wrist_rot_jitter_camera_rad": [round(v, 6) for v in rot_ref],
        "wrist_pos_jitter_m": [round(v, 6) for v in pos_jitter],
        "wrist_frame_samples": frame_samples,
        "noise_fit": fit,
        "hand_size_m_median": round(float(np.median(L[det])), 5),
        "hand_size_rel_jitter": round(float(size_jitter), 6),
        "hand_size_rel_std_total": round(float(np.std(size_rel[det])), 6),
        "depth_m_median": round(depth_median, 4),
        "detect_s_per_frame": None if detect_s_per_frame is None else round(float(detect_s_per_frame), 5),
    }
    if detect_s_per_frame is None:
        measured["lag_note"] = "no estimator timing given: lag_frames = 0"
    method = {
        "window": window,
        "polyorder": 2,
        "noise_fit": (
            "fit_vision_noise: jitter_m, finger_jitter_m, rigid_rot_rad by non-negative least squares on the keypoint "
            "and wrist-rotation measures (human_hand model coefficients); rigid_pos_m from the wrist position"
        ),
        "jitter": "std of the Savitzky-Golay residual of the centroid-removed keypoints / sqrt(1 - h0) / sqrt(20/21)",
        "depth_bias": "hand-size relative jitter x median depth",
        "lag": "round((detect_s_per_frame + 0.5 / fps) * control_hz)",
        "wrist_frame": (
            "canonical wrist frame (fit_wrist_frame, as HandKeypoints.to_wrist) of the camera-frame keypoints; "
            "rotation: log(R_s^T R_t) per wrist axis (and log(R_t R_s^T) per camera axis), R_s the Savitzky-Golay "
            "fit of the rotation vectors of R_t R_ref^T; translation: residual of the wrist position per camera "
            "axis; each std / sqrt(1 - h0)"
        ),
    }
    return Calibration(noise, float(control_hz), round(lag_s, 5), measured, {"fps": float(fps)}, method)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def calibrate_video(
    video: str | os.PathLike[str],
    *,
    model_path: str | None = None,
    window: int = 5,
    control_hz: float = 20.0,
    max_frames: int | None = None,
) -> Calibration:
    """Run the SDK's MediaPipe estimator over ``video`` and measure it (:func:`measure_frames`).

    Raises:
        VideoSourceError: the video cannot be opened or is truncated.
        HandModelNotFoundError: no MediaPipe hand model.
        CalibrationError: too few frames with a hand.

    """
    cv2 = require("cv2", extra="vision")

    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator

    path = Path(video)
    cap = cv2.VideoCapture(str(path))
    fps = float(cap.get(cv2.CAP_PROP_FPS) or 30.0) if cap.isOpened() else 30.0
    cap.release()
    est = MediaPipeHandEstimator(path, model_path=model_path, fps=fps, max_frames=max_frames)
    try:
        t0 = time.perf_counter()
        frames = list(est.frames())
        wall = time.perf_counter() - t0
        detect_s = est.detect_seconds / max(len(frames), 1)
    finally:
        est.close()
    cal = measure_frames(frames, fps, window=window, control_hz=control_hz, detect_s_per_frame=detect_s)
    mediapipe = require("mediapipe", extra="vision")

    source = {
        "video": path.name,
        "bytes": path.stat().st_size,
        "sha256": _sha256(path),
        "fps": fps,
        "frames": len(frames),
        "mediapipe": getattr(mediapipe, "__version__", "unknown"),
        "wall_s": round(wall, 2),
    }
    return Calibration(cal.noise, cal.control_hz, cal.lag_s, cal.measured, source, cal.method)


def load_calibration(path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The calibration JSON (default: the committed ``dexshare/hand/calibration.json``).

    Raises:
        CalibrationError: the file is missing or not a calibration (the message says how to make one).

    """
    p = Path(path) if path is not None else CALIBRATION_PATH
    hint = "run `dexshare calibrate --video ../shared/data/human_hand_video.mp4 --write` to create it"
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise CalibrationError(f"no calibration file at {p}; {hint}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise CalibrationError(f"calibration file {p} cannot be read ({exc}); {hint}") from None
    if not isinstance(data, dict) or not isinstance(data.get("vision_noise"), dict) or "lag_s" not in data:
        raise CalibrationError(f"{p} is not a calibration (needs 'vision_noise', 'lag_s', 'control_hz'); {hint}")
    return data


def calibrated_noise(control_hz: float = 20.0, path: str | os.PathLike[str] | None = None) -> VisionNoise:
    """The calibrated :class:`VisionNoise`, its lag in frames of ``control_hz`` (``round(lag_s * control_hz)``)."""
    if not (isinstance(control_hz, (int, float)) and np.isfinite(control_hz) and control_hz > 0):
        raise InvalidFieldError("control_hz", control_hz, "a positive rate [Hz]")
    data = load_calibration(path)
    v = dict(data["vision_noise"])
    names = {"jitter_m", "dropout_prob", "depth_bias_m", "lag_frames"}
    optional = {"finger_jitter_m", "rigid_rot_rad", "rigid_pos_m"}  # absent in calibrations before the rigid part
    if not names <= set(v) <= names | optional:
        raise CalibrationError(f"vision_noise fields {sorted(v)}; valid fields: {sorted(names | optional)}")
    if abs(float(data.get("control_hz", 0.0)) - control_hz) > 1e-9:
        v["lag_frames"] = round(float(data["lag_s"]) * control_hz)
    return VisionNoise(
        jitter_m=float(v["jitter_m"]),
        dropout_prob=float(v["dropout_prob"]),
        depth_bias_m=float(v["depth_bias_m"]),
        lag_frames=int(v["lag_frames"]),
        finger_jitter_m=float(v.get("finger_jitter_m", 0.0)),
        rigid_rot_rad=tuple(v.get("rigid_rot_rad", (0.0, 0.0, 0.0))),
        rigid_pos_m=tuple(v.get("rigid_pos_m", (0.0, 0.0, 0.0))),
    )
