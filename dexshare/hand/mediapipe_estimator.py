"""``MediaPipeHandEstimator``: hand keypoints from a video file, a camera or a folder of images (MediaPipe Tasks).

Built on ``mediapipe.tasks.python.vision.HandLandmarker`` (mediapipe 1.2.3): VIDEO running mode for a video file
or a camera (timestamps strictly increasing, in ms), IMAGE mode for a folder of images. The model bundle is found
by :func:`dexshare.hand.model_bundle.find_hand_model` (explicit path > ``$DEXSHARE_HAND_MODEL`` > user cache >
``dexshare models download``).

**Keypoints.** The hand's *shape* comes from MediaPipe's world landmarks (metric, [m], origin at the hand's
centre, axes aligned with the camera: x right, y down, z forward). Their *position* in the camera frame is
approximate: a monocular camera does not measure depth, so the translation ``t`` is the least-squares solution
of ``project(world + t) = image landmarks`` under assumed pinhole intrinsics (``horizontal_fov_deg``, principal
point at the image centre, or an explicit ``camera_matrix``). Depth therefore scales with the assumed focal
length and with MediaPipe's estimate of the hand's size (an error of x % in either is about x % in depth); the
image-plane position and the wrist *rotation* are well measured. The frames carry ``info["reprojection_px"]``
(RMS residual of that fit). Keypoints are reported in the camera frame (``frame="camera"``); the retargeters
convert them to the canonical wrist frame, whose pose in the camera, ``T_ref_wrist``, drives the wrist delta
action (``dexshare.retarget.wrist``).

**Handedness.** Measured with mediapipe 1.2.3 on the shared, non-mirrored recording of a right hand
(``shared/data/human_hand_video.mp4``): all 621 frames are labelled ``Right``, and the world landmarks are
geometrically a right hand (fitted as a right hand, every fingertip lies on the palm side of its MCP: the fingers
curl into the palm; fitted as a left hand they would bend backwards by up to 8 cm). So the label describes the
hand *as it appears in the image given to MediaPipe*. The rule used here:

- ``mirrored_input=False`` (default; a video file, a world-facing camera, unflipped frames): the label is the
  operator's hand;
- ``mirrored_input=True`` (a selfie-view stream that was flipped left-right, as webcam previews often are): the
  image shows the mirror image of the hand, so both the label and the geometry are mirrored back (the side
  flips and the camera-frame x flips: ``HandKeypoints.mirrored``).

Every detected hand also gets ``info["geometric_side"]`` (the side whose fit makes the fingers curl into the
palm) and ``info["handedness_agrees"]``; the label decides ``side``.

**No hand** gives ``HandFrame(keypoints=None)``, never zeros. A video that cannot be opened, or that ends before
the frame count in its header (truncated), raises :class:`VideoSourceError` naming the file and the frame; a
camera index that does not open raises it too (never an empty stream).
"""

from __future__ import annotations

import ctypes
import math
import os
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError, ResultTakenError, UnknownChoiceError, VideoSourceError
from dexshare.extras import require
from dexshare.hand._threads import Prefetch
from dexshare.hand.estimator import HandEstimator, HandFrame
from dexshare.hand.keypoints import HandKeypoints, palm_curl
from dexshare.hand.sources import _with_image, classify_source, read_camera, read_images, read_video

MODES = ("video", "image")
SIDE_FILTERS = ("any", "left", "right")


@dataclass(frozen=True)
class MediaPipeConfig:
    """Options of :class:`MediaPipeHandEstimator`.

    Attributes:
        model_path: the ``hand_landmarker.task`` bundle; ``None`` looks it up (see the module docstring).
        mirrored_input: the frames are mirror images (selfie view): mirror the label and the geometry back.
        num_hands: how many hands MediaPipe looks for; the frame reports the best-scored one of ``side``.
        side: ``any`` (the best-scored hand), or only a ``left`` / ``right`` hand (after normalisation).
        min_detection_confidence, min_presence_confidence, min_tracking_confidence: MediaPipe's thresholds.
        horizontal_fov_deg: assumed horizontal field of view [deg] for the camera translation (ignored with
            ``camera_matrix``).
        camera_matrix: optional 3x3 intrinsics ``((fx, 0, cx), (0, fy, cy), (0, 0, 1))`` [px].
        fps: frame rate [Hz] for timestamps where the source has none (image folders, a video without a rate).
        prefetch: frames decoded ahead by the reader thread (bounded: memory stays constant).
        pipelined: decode and infer in background threads (:meth:`MediaPipeHandEstimator.frames`); ``False``:
            everything in the iterating thread, one frame after the other (the same frames, the same results:
            the reference the pipelined stream is tested against).
        max_frames: stop after this many frames (``None``: the whole source).

    """

    model_path: str | None = None
    mirrored_input: bool = False
    num_hands: int = 1
    side: str = "any"
    min_detection_confidence: float = 0.5
    min_presence_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    horizontal_fov_deg: float = 60.0
    camera_matrix: tuple[tuple[float, float, float], ...] | None = None
    fps: float = 30.0
    prefetch: int = 4
    pipelined: bool = True
    max_frames: int | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.num_hands, int) and 1 <= self.num_hands <= 4):
            raise InvalidFieldError("num_hands", self.num_hands, "an integer in 1..4")
        if self.side not in SIDE_FILTERS:
            raise UnknownChoiceError("hand side filter", self.side, SIDE_FILTERS)
        for name in ("min_detection_confidence", "min_presence_confidence", "min_tracking_confidence"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise InvalidFieldError(name, v, "a confidence in [0, 1]")
        if not 1.0 < self.horizontal_fov_deg < 179.0:
            raise InvalidFieldError("horizontal_fov_deg", self.horizontal_fov_deg, "a field of view in (1, 179) deg")
        if self.camera_matrix is not None:
            K = np.asarray(self.camera_matrix, dtype=float)
            if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
                raise InvalidFieldError("camera_matrix", self.camera_matrix, "3x3 intrinsics with fx, fy > 0 [px]")
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise InvalidFieldError("fps", self.fps, "a positive frame rate [Hz]")
        if not (isinstance(self.prefetch, int) and self.prefetch >= 1):
            raise InvalidFieldError("prefetch", self.prefetch, "an integer >= 1")
        if self.max_frames is not None and not (isinstance(self.max_frames, int) and self.max_frames >= 0):
            raise InvalidFieldError("max_frames", self.max_frames, "None or an integer >= 0")


# ---------------------------------------------------------------------------------------------- sources
def geometric_side(world: np.ndarray) -> str:
    """The side whose canonical fit makes the fingers curl into the palm (:func:`~dexshare.hand.keypoints.palm_curl`).

    Fitted as a right hand, a right hand's fingertips lie on +x (the palm side) of their MCPs; a left hand's on -x.
    """
    return "right" if palm_curl(world, "right") >= 0 else "left"


def camera_translation(world: np.ndarray, uv: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, float]:
    """Translation ``t`` [m] so that ``world + t`` projects onto the pixels ``uv`` (21, 2); and the RMS residual [px].

    Linear least squares of ``fx (X + tx) = (u - cx)(Z + tz)``, ``fy (Y + ty) = (v - cy)(Z + tz)`` (world
    landmark axes aligned with the camera's, as MediaPipe's are).
    """
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    u, v = uv[:, 0] - cx, uv[:, 1] - cy
    n = world.shape[0]
    A = np.zeros((2 * n, 3))
    b = np.empty(2 * n)
    A[:n, 0], A[:n, 2], b[:n] = fx, -u, u * world[:, 2] - fx * world[:, 0]
    A[n:, 1], A[n:, 2], b[n:] = fy, -v, v * world[:, 2] - fy * world[:, 1]
    t = np.linalg.lstsq(A, b, rcond=None)[0]
    P = world + t
    z = np.where(np.abs(P[:, 2]) > 1e-9, P[:, 2], 1e-9)
    res = np.concatenate([fx * P[:, 0] / z - u, fy * P[:, 1] / z - v])
    return t, float(np.sqrt(np.mean(res**2)))


# ---------------------------------------------------------------------------------------------- estimator
class MediaPipeHandEstimator(HandEstimator):
    """Hand keypoints from MediaPipe's HandLandmarker (Tasks API); see the module docstring.

    Args:
        source: a video file, a camera index (``0`` or ``"0"``), a folder of images, or ``None`` to call
            :meth:`estimate` on your own frames (``mode`` then says VIDEO or IMAGE running mode).
        config: :class:`MediaPipeConfig`; keyword ``options`` override its fields.
        mode: for ``source=None`` only: ``video`` (timestamps must increase) or ``image``.

    Raises:
        VideoSourceError: the source does not exist or is not a valid kind.
        HandModelNotFoundError: no model bundle (the message names every place looked at).
        HandModelFormatError: the model file is not a MediaPipe ``.task`` bundle.

    """

    def __init__(
        self,
        source: str | os.PathLike[str] | int | None = None,
        config: MediaPipeConfig | None = None,
        *,
        mode: str = "video",
        **options: Any,
    ) -> None:
        from dataclasses import fields, replace

        from dexshare.errors import UnknownFieldError
        from dexshare.hand.model_bundle import find_hand_model, not_a_bundle

        require("mediapipe", extra="vision")
        names = [f.name for f in fields(MediaPipeConfig)]
        for key in options:
            if key not in names:
                raise UnknownFieldError(key, names)
        self.config = replace(config or MediaPipeConfig(), **options)
        if source is None:
            if mode not in MODES:
                raise UnknownChoiceError("running mode", mode, MODES)
            self.kind, self.location = "frames", None
        else:
            self.kind, self.location = classify_source(source)
            mode = "image" if self.kind == "images" else "video"
        self.mode = mode
        self.source = source
        self.model_path = find_hand_model(self.config.model_path)
        from mediapipe.tasks.python import vision
        from mediapipe.tasks.python.core.base_options import BaseOptions

        running = vision.RunningMode.VIDEO if mode == "video" else vision.RunningMode.IMAGE
        c = self.config
        opts = vision.HandLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(self.model_path)),
            running_mode=running,
            num_hands=c.num_hands,
            min_hand_detection_confidence=c.min_detection_confidence,
            min_hand_presence_confidence=c.min_presence_confidence,
            min_tracking_confidence=c.min_tracking_confidence,
        )
        try:
            self._landmarker: Any = vision.HandLandmarker.create_from_options(opts)
        except (RuntimeError, ValueError) as exc:  # a zip whose models MediaPipe cannot load
            raise not_a_bundle(self.model_path, f"MediaPipe cannot load it ({exc})") from None
        #: MediaPipe's C detection call made from the calling thread (see :class:`DirectDetect`), or ``None``
        #: where this mediapipe build lacks the internals it needs (then the public ``detect*`` methods are used).
        self.direct = DirectDetect.attach(self._landmarker, video=mode == "video")
        self._last_ms = -1
        self._prefetch: list[Prefetch] | None = None
        self._K_cache: dict[tuple[int, int], np.ndarray] = {}
        #: Seconds spent inside MediaPipe's ``detect*`` calls so far (the benchmark's raw figure).
        self.detect_seconds = 0.0

    # ------------------------------------------------------------------------------------------ frames
    def _reader(self) -> Iterator[tuple[int, float, np.ndarray]]:
        loc = self.location
        if self.kind == "video" and loc is not None:
            return read_video(loc, self.config.fps)
        if self.kind == "camera" and loc is not None:
            return read_camera(int(loc))
        if self.kind == "images" and loc is not None:
            return read_images(loc, self.config.fps)
        raise VideoSourceError("(none)", "this estimator has no source; call estimate(rgb, timestamp) instead")

    def frames(self) -> Iterator[HandFrame]:
        """Decode and estimate every frame of the source, as a three-stage pipeline.

        Decoding (``prefetch`` frames ahead) and MediaPipe's inference each run in a background thread; the
        conversion of MediaPipe's result into :class:`HandKeypoints` (Python, holding the GIL) runs in the
        thread that iterates, so the inference thread does nothing but infer. Memory stays bounded (the queues
        hold at most ``prefetch`` decoded and two inferred frames). With ``pipelined=False`` the three stages
        run one after the other in the iterating thread.

        Every frame's ``info["captured_s"]`` is the ``time.monotonic()`` [s] at which it reached the inference
        stage: for a file, the moment a camera running at the estimator's rate would deliver it; for a camera it
        leaves out the time the frame waited in the decode queue (at most ``prefetch`` frames).
        """
        reader = self._reader()
        if self.kind == "camera":  # open the camera now: a camera that does not open is an error, not an empty stream
            first = next(reader)
            reader = _chain_first(first, reader)
        if not self.config.pipelined:
            return self._sequential(reader)
        decoded = Prefetch(_with_image(reader), self.config.prefetch, name="dexshare-decode")
        detected = Prefetch(self._detect_stream(decoded), 2, name="dexshare-detect")
        self._prefetch = [detected, decoded]
        return PipelinedFrames(self, detected)

    def _sequential(self, reader: Iterator[tuple[int, float, np.ndarray]]) -> Iterator[HandFrame]:
        for index, t, width, height, captured, result in self._detect_stream(_with_image(reader)):
            yield self._frame(result, width, height, t, index, captured)

    def _detect_stream(self, decoded: Iterable[tuple[int, float, np.ndarray, Any]]) -> Iterator[tuple[Any, ...]]:
        limit = self.config.max_frames
        convert = not self.config.pipelined
        for n, (index, t, rgb, image) in enumerate(decoded):
            if limit is not None and n >= limit:
                return
            captured = time.monotonic()
            yield index, t, rgb.shape[1], rgb.shape[0], captured, self._detect(rgb, t, index, image, convert=convert)

    def estimate(self, rgb: np.ndarray, timestamp: float, index: int = 0) -> HandFrame:
        """Estimate the hand in one RGB image (H, W, 3) uint8 taken at ``timestamp`` [s].

        In VIDEO mode timestamps must increase (MediaPipe tracks the hand between frames); two frames within the
        same millisecond get consecutive millisecond stamps.
        """
        arr = np.asarray(rgb)
        result = self._detect(arr, timestamp, index, None)
        return self._frame(result, arr.shape[1], arr.shape[0], timestamp, index)

    def _detect(self, rgb: np.ndarray, timestamp: float, index: int, image: Any, convert: bool = True) -> Any:
        """MediaPipe's raw result for one frame (``image``: its ``mp.Image``, built here when ``None``).

        ``convert=False`` (the pipeline's inference thread) may return a :class:`PendingResult` to be taken by the
        thread that converts it; :attr:`detect_seconds` then excludes that conversion.
        """
        import mediapipe as mp

        arr = np.asarray(rgb)
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
            raise VideoSourceError(
                str(self.source), f"expected an RGB image (H, W, 3) uint8, got {arr.shape} {arr.dtype}", frame=index
            )
        if not math.isfinite(timestamp):
            raise InvalidFieldError("timestamp", timestamp, "a finite time [s]")
        if image is None:
            image = mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(arr))
        t0 = time.perf_counter()
        if self.mode == "video":
            ms = round(timestamp * 1000.0)
            if ms <= self._last_ms:
                if timestamp * 1000.0 < self._last_ms - 0.5:
                    raise InvalidFieldError(
                        "timestamp", timestamp, f"a time after the previous frame's {self._last_ms} ms"
                    )
                ms = self._last_ms + 1
            self._last_ms = ms
            if self.direct is not None:
                result = self.direct(image, ms, convert=convert)
            else:
                result = self._landmarker.detect_for_video(image, ms)
        elif self.direct is not None:
            result = self.direct(image, convert=convert)
        else:
            result = self._landmarker.detect(image)
        self.detect_seconds += time.perf_counter() - t0
        return result

    def _K(self, width: int, height: int) -> np.ndarray:
        key = (width, height)
        if key not in self._K_cache:
            if self.config.camera_matrix is not None:
                self._K_cache[key] = np.asarray(self.config.camera_matrix, dtype=float)
            else:
                f = (width / 2.0) / math.tan(math.radians(self.config.horizontal_fov_deg) / 2.0)
                self._K_cache[key] = np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])
        return self._K_cache[key]

    def _frame(
        self, result: Any, width: int, height: int, timestamp: float, index: int, captured: float | None = None
    ) -> HandFrame:
        info: dict[str, Any] = {"hands": len(result.hand_world_landmarks), "mode": self.mode}
        if captured is not None:
            info["captured_s"] = captured
        best: HandKeypoints | None = None
        for k, world_lm in enumerate(result.hand_world_landmarks):
            category = result.handedness[k][0]
            label = str(category.category_name).lower()
            if label not in ("left", "right"):
                continue
            world = np.array([[p.x, p.y, p.z] for p in world_lm], dtype=float)
            image_lm = result.hand_landmarks[k]
            uv = np.array([[p.x * width, p.y * height] for p in image_lm], dtype=float)
            vis = [p.visibility if p.visibility is not None else p.presence for p in image_lm]
            conf = None if any(v is None for v in vis) else np.clip(np.asarray(vis, dtype=float), 0.0, 1.0)
            t, res_px = camera_translation(world, uv, self._K(width, height))
            geo = geometric_side(world)
            kp = HandKeypoints(
                world + t,
                frame="camera",
                side=label,  # type: ignore[arg-type]
                confidence=conf,
                timestamp=timestamp,
                info={
                    "handedness_label": category.category_name,
                    "handedness_score": float(category.score),
                    "reprojection_px": res_px,
                    "depth_m": float(t[2]),
                    "translation": "approximate: least-squares reprojection of the world landmarks, assumed intrinsics",
                    "per_point_confidence": conf is not None,
                },
            )
            if self.config.mirrored_input:
                kp = kp.mirrored()
                geo = "left" if geo == "right" else "right"
            kp.info["geometric_side"] = geo
            kp.info["handedness_agrees"] = geo == kp.side
            if self.config.side != "any" and kp.side != self.config.side:
                continue
            if best is None or kp.info["handedness_score"] > best.info["handedness_score"]:
                best = kp
        if best is not None:
            info["handedness_score"] = best.info["handedness_score"]
        return HandFrame(index, float(timestamp), best, info)

    def close(self) -> None:
        """Stop the reader thread and release MediaPipe."""
        for stage in self._prefetch or ():
            stage.close()
        self._prefetch = None
        lm, self._landmarker = self._landmarker, None
        if lm is not None:
            if self.direct is not None:
                with self.direct.lock:  # never free the landmarker under a detection still running in a thread
                    self.direct.closed = True
                    lm.close()
            else:
                lm.close()

    def __del__(self) -> None:  # mediapipe's own __del__ fails at interpreter exit; close while we still can
        try:
            self.close()
        except Exception:
            pass


class PipelinedFrames:
    """The frames of :meth:`MediaPipeHandEstimator.frames` made by its decode and inference threads.

    An iterator of :class:`HandFrame`: each MediaPipe result is converted in the thread that takes it. It is
    *produced in the background*: :meth:`next_frame` waits at most ``timeout`` [s] for the next frame, so that a
    consumer that must not block (the live loop's :class:`~dexshare.teleop.feed.FrameFeed`) or that overlaps its
    own work (``RetargetPipeline.run(overlap=True)``) needs no thread of its own for it. :meth:`close` stops the
    threads.
    """

    def __init__(self, estimator: MediaPipeHandEstimator, detected: Prefetch) -> None:
        self._estimator = estimator
        self._detected = detected

    def __iter__(self) -> PipelinedFrames:
        return self

    def __next__(self) -> HandFrame:
        _, item = self._detected.get(None)  # without a timeout: the next item, or StopIteration
        return self._convert(item)

    def next_frame(self, timeout: float | None) -> HandFrame | None:
        """The next frame, or ``None`` if none came within ``timeout`` [s] (``None``: wait for it).

        Raises:
            StopIteration: the source has ended.

        """
        ok, item = self._detected.get(timeout)
        return self._convert(item) if ok else None

    def _convert(self, item: tuple[Any, ...]) -> HandFrame:
        index, t, width, height, captured, result = item
        if isinstance(result, PendingResult):
            result = result.take()
        return self._estimator._frame(result, width, height, t, index, captured)

    def close(self) -> None:
        """Stop the decode and inference threads."""
        for stage in self._estimator._prefetch or ():
            stage.close()
        self._estimator._prefetch = None


class DirectDetect:
    """MediaPipe's C detection function called from the calling thread, without mediapipe's ``SerialDispatcher``.

    mediapipe 1.2.3 sends every C call of a task (``detect_for_video``, then ``CloseResult``) to a one-worker
    ``ThreadPoolExecutor`` and waits for its future. Each call is then two thread hand-offs, and every hand-off
    must take the GIL. When another thread runs Python (the pipeline's decode glue, keypoint conversion and
    retargeting), each wait can last up to the interpreter's switch interval (5 ms), several times the detection
    itself. This class makes the same C call, with the same arguments and result conversion, from the calling
    thread (one GIL re-acquisition is left, after the C call returns); ``dexshare bench video`` compares both.

    Same results bit for bit: ``tests/test_hand_mediapipe.py`` checks it against the public ``detect_for_video``. Uses
    three private names of mediapipe 1.2.3 (pinned in ``pyproject.toml``): ``HandLandmarker._lib._lib`` (the
    ``ctypes.CDLL``), ``HandLandmarker._handle`` and ``hand_landmarker.MpHandLandmarkerResultC``. :meth:`attach`
    returns ``None`` when any of them is missing, and the estimator then uses the public methods.

    One estimator's detections are serialised by :attr:`lock`, which :meth:`MediaPipeHandEstimator.close` also
    takes, so the landmarker is never freed while one of its detections is running.
    """

    def __init__(self, landmarker: Any, video: bool) -> None:
        from mediapipe.tasks.python.core import mediapipe_c_utils
        from mediapipe.tasks.python.vision import hand_landmarker as hl

        lib = landmarker._lib._lib
        self._handle = landmarker._handle
        self._fn = lib.MpHandLandmarkerDetectForVideo if video else lib.MpHandLandmarkerDetectImage
        self._close_result = lib.MpHandLandmarkerCloseResult
        self._free_error = lib.MpErrorFree
        self._result_type = hl.MpHandLandmarkerResultC
        self._from_ctypes = hl.HandLandmarkerResult.from_ctypes
        self._to_exception = mediapipe_c_utils.convert_to_exception
        self.video = video
        self.lock = threading.Lock()
        self.closed = False

    @classmethod
    def attach(cls, landmarker: Any, video: bool) -> DirectDetect | None:
        """A direct caller for ``landmarker``, or ``None`` where mediapipe's internals differ from 1.2.3's."""
        try:
            direct = cls(landmarker, video)
        except (AttributeError, ImportError):
            return None
        if not isinstance(direct._handle, ctypes.c_void_p) or not direct._fn.argtypes:
            return None  # not registered the way 1.2.3 registers it: keep the public path
        return direct

    def __call__(self, image: Any, timestamp_ms: int | None = None, *, convert: bool = True) -> Any:
        """``HandLandmarkerResult`` for ``image`` (VIDEO mode: at ``timestamp_ms``), as the public method gives.

        ``convert=False`` returns a :class:`PendingResult` instead: the C result, converted to Python (and freed)
        by its ``take()`` in whichever thread needs it, so that the inference thread runs no Python beyond the call.
        """
        result = self._result_type()
        error = ctypes.c_char_p()
        with self.lock:
            if self.closed:
                raise VideoSourceError("(closed)", "the estimator was closed; create a new one", frame=0)
            if self.video:
                status = self._fn(
                    self._handle,
                    image._image_ptr,
                    None,
                    int(timestamp_ms or 0),
                    ctypes.byref(result),
                    ctypes.byref(error),
                )
            else:
                status = self._fn(self._handle, image._image_ptr, None, ctypes.byref(result), ctypes.byref(error))
        try:
            exc = self._to_exception(status, error)
        finally:
            if error.value is not None:
                self._free_error(error)
        if exc is not None:
            raise exc
        pending = PendingResult(self, result)
        return pending.take() if convert else pending


class PendingResult:
    """A detection's C result not yet converted: :meth:`take` converts and frees it; dropped untaken, it is freed."""

    __slots__ = ("_c", "_direct")

    def __init__(self, direct: DirectDetect, c_result: Any) -> None:
        self._direct = direct
        self._c: Any = c_result

    def take(self) -> Any:
        """The ``HandLandmarkerResult`` (once: the C memory is freed here)."""
        c, self._c = self._c, None
        if c is None:
            raise ResultTakenError("PendingResult.take() called twice: the result was converted and freed already")
        try:
            return self._direct._from_ctypes(c)
        finally:
            self._direct._close_result(ctypes.byref(c))

    def __del__(self) -> None:
        c, self._c = getattr(self, "_c", None), None
        if c is not None:
            self._direct._close_result(ctypes.byref(c))


def _chain_first(
    first: tuple[int, float, np.ndarray], rest: Iterator[tuple[int, float, np.ndarray]]
) -> Iterator[tuple[int, float, np.ndarray]]:
    yield first
    yield from rest
