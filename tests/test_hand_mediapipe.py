"""MediaPipeHandEstimator on the real recording, its sources and bad inputs, and the hand-model lookup/download."""

from __future__ import annotations

import functools
import http.server
import threading
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import shared_file

from dexshare.cli import main
from dexshare.errors import HandModelFormatError, HandModelNotFoundError, ModelDownloadError, VideoSourceError
from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator, geometric_side
from dexshare.hand.model_bundle import (
    BUNDLE_MEMBERS,
    HAND_MODEL_SHA256,
    download_hand_model,
    find_hand_model,
    sha256_of,
)
from dexshare.hand.sources import read_video


@pytest.fixture(scope="module")
def video() -> Path:
    return shared_file("data/human_hand_video.mp4")


@pytest.fixture(scope="module")
def model() -> Path:
    return shared_file("models/hand_landmarker.task")


@pytest.fixture(scope="module")
def first_frames(video) -> list[tuple[int, float, np.ndarray]]:
    out = []
    for item in read_video(video):
        out.append(item)
        if len(out) == 40:
            break
    return out


# ------------------------------------------------------------------------------------------ model bundle
def test_shared_model_is_the_official_bundle(model):
    assert sha256_of(model) == HAND_MODEL_SHA256
    assert HAND_MODEL_SHA256.startswith("fbc2a300") and HAND_MODEL_SHA256.endswith("cde1")


def test_model_lookup_order(tmp_path, monkeypatch):
    monkeypatch.setenv("DEXSHARE_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("DEXSHARE_HAND_MODEL", raising=False)
    with pytest.raises(HandModelNotFoundError) as exc:
        find_hand_model()
    msg = str(exc.value)
    for place in (
        "explicit path",
        "$DEXSHARE_HAND_MODEL",
        str(tmp_path / "cache" / "hand_landmarker.task"),
        "dexshare models download",
    ):
        assert place in msg
    cache = tmp_path / "cache" / "hand_landmarker.task"
    cache.parent.mkdir()
    env, explicit = tmp_path / "env.task", tmp_path / "explicit.task"
    for bundle in (cache, env, explicit):  # the lookup checks the files are .task bundles (zips of the models)
        with zipfile.ZipFile(bundle, "w") as z:
            for member in BUNDLE_MEMBERS:
                z.writestr(member, bundle.name)
    assert find_hand_model() == cache
    monkeypatch.setenv("DEXSHARE_HAND_MODEL", str(env))
    assert find_hand_model() == env
    assert find_hand_model(explicit) == explicit
    # A path that is named but missing is an error, not a silent fall-through to the next place.
    with pytest.raises(HandModelNotFoundError, match="no such file"):
        find_hand_model(tmp_path / "typo.task")
    monkeypatch.setenv("DEXSHARE_HAND_MODEL", str(tmp_path / "typo.task"))
    with pytest.raises(HandModelNotFoundError, match="no such file"):
        find_hand_model()
    # A file that is found but is not a bundle is named as such (MediaPipe would say "Unable to open zip archive").
    (tmp_path / "typo.task").write_bytes(b"not a zip")
    with pytest.raises(HandModelFormatError, match="not a zip archive"):
        find_hand_model()


@pytest.fixture
def local_server(model):
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    handler = functools.partial(Quiet, directory=str(model.parent))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def test_download_from_a_local_server_fills_the_cache(tmp_path, monkeypatch, local_server):
    monkeypatch.setenv("DEXSHARE_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("DEXSHARE_HAND_MODEL", raising=False)
    url = f"{local_server}/{'hand_landmarker.task'}"
    result = CliRunner().invoke(main, ["models", "download", "--url", url])
    assert result.exit_code == 0, result.output
    cached = tmp_path / "cache" / "hand_landmarker.task"
    assert result.output.strip() == str(cached) and sha256_of(cached) == HAND_MODEL_SHA256
    assert find_hand_model() == cached
    result = CliRunner().invoke(main, ["models", "path"])
    assert result.exit_code == 0 and result.output.strip() == str(cached)
    # A wrong checksum is refused and leaves nothing behind.
    dest = tmp_path / "other" / "m.task"
    with pytest.raises(ModelDownloadError, match="expected 0000"):
        download_hand_model(dest, url=url, sha256="0" * 64)
    assert not dest.exists() and not list(dest.parent.glob("*"))


def test_download_errors_are_clear(tmp_path, model):
    # file:// works (an offline mirror); a closed port is a clear network error naming the URL.
    dest = download_hand_model(tmp_path / "a.task", url=model.as_uri())
    assert sha256_of(dest) == HAND_MODEL_SHA256
    with pytest.raises(ModelDownloadError, match=r"127\.0\.0\.1:9/hand_landmarker\.task"):
        download_hand_model(tmp_path / "b.task", url="http://127.0.0.1:9/hand_landmarker.task", timeout_s=5)
    assert not (tmp_path / "b.task").exists()
    result = CliRunner().invoke(
        main,
        [
            "models",
            "download",
            "--dest",
            str(tmp_path / "c.task"),
            "--url",
            "http://127.0.0.1:9/x.task",
            "--timeout",
            "5",
        ],
    )
    assert result.exit_code != 0 and "ModelDownloadError" in result.output


# ------------------------------------------------------------------------------------------ estimator
def test_video_keypoints_handedness_and_shape(video, model, human_keypoints_file):
    ref = np.load(human_keypoints_file)
    with MediaPipeHandEstimator(video, model_path=str(model), max_frames=45) as est:
        frames = list(est.frames())
    assert [f.index for f in frames] == list(range(45))
    np.testing.assert_allclose([f.timestamp for f in frames], np.arange(45) / 30.0)
    assert all(f.detected for f in frames)
    errors = []
    for f in frames:
        kp = f.keypoints
        assert kp.frame == "camera" and kp.side == "right" and kp.info["handedness_label"] == "Right"
        assert kp.info["geometric_side"] == "right" and kp.info["handedness_agrees"]
        assert 0.2 < kp.info["depth_m"] < 2.0 and kp.info["reprojection_px"] < 25.0
        # The canonical hand shape is the recorded one (that recording was made from the same landmarks).
        local = kp.to_wrist().positions
        errors.append(np.linalg.norm(local - ref[f.index], axis=1).mean())
        # The fingers curl into the palm (+x of the canonical frame): the geometry is a right hand.
        assert np.all(local[[8, 12, 16, 20], 0] - local[[5, 9, 13, 17], 0] > 0)
    # (the recording settles over its first frames: 8 mm at frame 0, then below 1 mm)
    assert np.median(errors) < 1e-3 and max(errors) < 1e-2, errors


def test_mirrored_input_rule(first_frames, model):
    """Flipped frames (a selfie view) look like a left hand; ``mirrored_input`` mirrors label and geometry back."""
    plain = MediaPipeHandEstimator(None, model_path=str(model))
    as_seen = MediaPipeHandEstimator(None, model_path=str(model))
    undone = MediaPipeHandEstimator(None, model_path=str(model), mirrored_input=True)
    diffs = []
    try:
        for i, t, rgb in first_frames[:20]:
            flipped = np.ascontiguousarray(rgb[:, ::-1])
            a = plain.estimate(rgb, t, i).keypoints
            b = as_seen.estimate(flipped, t, i).keypoints
            c = undone.estimate(flipped, t, i).keypoints
            assert b.side == "left" and b.info["handedness_label"] == "Left" and b.info["geometric_side"] == "left"
            assert c.side == "right" and c.info["geometric_side"] == "right"
            assert geometric_side(c.positions) == "right"
            diffs.append(np.linalg.norm(c.to_wrist().positions - a.to_wrist().positions, axis=1).mean())
    finally:
        for e in (plain, as_seen, undone):
            e.close()
    # MediaPipe is not exactly mirror-equivariant: the mirrored-back hand matches to a few millimetres.
    assert np.median(diffs) < 8e-3 and max(diffs) < 1.5e-2, diffs


def test_no_hand_is_none_never_zeros(model, first_frames):
    est = MediaPipeHandEstimator(None, model_path=str(model), mode="image")
    rng = np.random.default_rng(0)
    try:
        for img in (np.zeros((480, 640, 3), np.uint8), rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)):
            frame = est.estimate(img, 0.0)
            assert frame.keypoints is None and not frame.detected and frame.info["hands"] == 0
        assert est.estimate(first_frames[0][2], 0.0).detected
        with pytest.raises(VideoSourceError, match="uint8"):
            est.estimate(np.zeros((4, 4)), 0.0)
    finally:
        est.close()


def test_image_folder_source(tmp_path, model, first_frames):
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"f{k}.png"), cv2.cvtColor(first_frames[10 * k][2], cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(tmp_path / "f3.png"), np.zeros((120, 160, 3), np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    with MediaPipeHandEstimator(tmp_path, model_path=str(model), fps=10.0) as est:
        assert est.mode == "image"
        frames = list(est.frames())
    assert [f.detected for f in frames] == [True, True, True, False]
    np.testing.assert_allclose([f.timestamp for f in frames], [0.0, 0.1, 0.2, 0.3])
    (tmp_path / "f4.png").write_bytes(b"garbage")
    with MediaPipeHandEstimator(tmp_path, model_path=str(model)) as est:
        with pytest.raises(VideoSourceError, match=r"f4\.png at frame 4"):
            list(est.frames())


def test_bad_sources_raise_naming_file_and_frame(tmp_path, model):
    with pytest.raises(VideoSourceError, match="valid sources"):
        MediaPipeHandEstimator(tmp_path / "missing.mp4", model_path=str(model))
    bad = tmp_path / "bad.mp4"
    bad.write_text("not a video")
    with MediaPipeHandEstimator(bad, model_path=str(model)) as est:
        with pytest.raises(VideoSourceError, match=r"bad\.mp4 at frame 0"):
            list(est.frames())
    # A truncated file: the header announces 20 frames, the data holds about half of them.
    full = tmp_path / "full.avi"
    writer = cv2.VideoWriter(str(full), cv2.VideoWriter_fourcc(*"MJPG"), 30, (160, 120))
    rng = np.random.default_rng(0)
    for _ in range(20):
        writer.write(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8))
    writer.release()
    data = full.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    assert len(list(read_video(full))) == 20
    with pytest.raises(VideoSourceError, match=r"cut\.avi at frame \d+: .*of the 20 frames.*truncated"):
        list(read_video(cut))
    with MediaPipeHandEstimator(cut, model_path=str(model)) as est:
        with pytest.raises(VideoSourceError, match="truncated"):
            list(est.frames())


def test_camera_that_does_not_open_is_an_error(model):
    with MediaPipeHandEstimator(57, model_path=str(model)) as est:
        assert est.kind == "camera"
        with pytest.raises(VideoSourceError, match="camera 57 at frame 0: cannot be opened"):
            next(iter(est.frames()))


# ------------------------------------------------------------------------------------------ direct C call
def _estimates(est: MediaPipeHandEstimator, frames) -> list:
    out = []
    for i, t, rgb in frames:
        f = est.estimate(rgb, t, i)
        out.append(None if f.keypoints is None else (f.keypoints.positions, f.keypoints.side, f.info["hands"]))
    return out


@pytest.mark.parametrize("mode", ["video", "image"])
def test_direct_call_equals_the_public_api_bit_for_bit(model, first_frames, mode):
    direct = MediaPipeHandEstimator(None, model_path=str(model), mode=mode)
    public = MediaPipeHandEstimator(None, model_path=str(model), mode=mode)
    public.direct = None
    try:
        assert direct.direct is not None, "mediapipe 1.2.3's internals moved: DirectDetect no longer attaches"
        a, b = _estimates(direct, first_frames[:20]), _estimates(public, first_frames[:20])
    finally:
        direct.close()
        public.close()
    assert all(x is not None for x in a)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]


def test_pipeline_frames_take_pending_results_in_order(video, model):
    from dexshare.errors import ResultTakenError
    from dexshare.hand.mediapipe_estimator import PendingResult

    with MediaPipeHandEstimator(video, model_path=str(model), max_frames=15) as est:
        streamed = [(f.index, f.keypoints.positions) for f in est.frames()]
    public = MediaPipeHandEstimator(None, model_path=str(model), mode="video")
    public.direct = None
    try:
        frames = [item for _, item in zip(range(15), read_video(video), strict=False)]
        expected = _estimates(public, frames)
    finally:
        public.close()
    assert [i for i, _ in streamed] == list(range(15))
    for (_, pos), exp in zip(streamed, expected, strict=True):
        np.testing.assert_array_equal(pos, exp[0])
    # a pending result converts once, and a dropped one is freed without being taken
    est = MediaPipeHandEstimator(None, model_path=str(model), mode="video")
    try:
        import mediapipe as mp

        image = mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(frames[0][2]))
        pending = est.direct(image, 1, convert=False)
        assert isinstance(pending, PendingResult)
        assert len(pending.take().hand_landmarks) == 1
        with pytest.raises(ResultTakenError, match="twice"):
            pending.take()
        del pending
        dropped = est.direct(image, 2, convert=False)
        del dropped
    finally:
        est.close()
    with pytest.raises(VideoSourceError, match="closed"):
        est.direct(image, 3)


def test_direct_call_falls_back_to_the_public_api_where_internals_differ():
    from dexshare.hand.mediapipe_estimator import DirectDetect

    class NotMediapipe123:
        _handle = None

    assert DirectDetect.attach(NotMediapipe123(), video=True) is None
    assert DirectDetect.attach(object(), video=False) is None
