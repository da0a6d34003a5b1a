"""Vision-noise calibration: the measure recovers known synthetic noise; the real video reproduces the JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from dexshare.errors import CalibrationError, InvalidFieldError
from dexshare.hand.calibration import (
    CALIBRATION_PATH,
    calibrate_video,
    calibrated_noise,
    fit_vision_noise,
    load_calibration,
    measure_frames,
)
from dexshare.hand.estimator import HandFrame
from dexshare.hand.synthetic import SyntheticHand, VisionNoise, pose_q, wrist_pose


def synthetic_frames(noise: VisionNoise, n: int = 600, fps: float = 30.0, seed: int = 1) -> list[HandFrame]:
    """A hand that opens and closes and moves slowly, seen by a tracker with known noise."""
    hand = SyntheticHand(noise=noise, seed=seed, fps=fps)
    frames = []
    for i in range(n):
        t = i / fps
        c = 0.5 - 0.5 * np.cos(2 * np.pi * 0.3 * t)
        q = (1 - c) * pose_q("open") + c * pose_q("power")
        T = wrist_pose([0.05 * np.sin(0.5 * t), 0.03 * np.cos(0.4 * t), 0.5], [0.2 * np.sin(0.3 * t), 0.0, 0.1])
        frames.append(HandFrame(i, t, hand.observe(q, T, t)))
    return frames


@pytest.mark.parametrize("jitter", [0.001, 0.004])
def test_measure_recovers_known_jitter_and_dropouts(jitter):
    cal = measure_frames(synthetic_frames(VisionNoise(jitter_m=jitter, dropout_prob=0.1)), 30.0)
    assert cal.measured["jitter_m"] == pytest.approx(jitter, rel=0.05)
    # the fit attributes independent noise mostly to the independent part (>= 80 % of the variance)
    assert cal.noise.jitter_m == pytest.approx(jitter, rel=0.1)
    assert cal.noise.dropout_prob == pytest.approx(0.1, abs=0.03)
    # independent noise moves the wrist keypoint by `jitter` per axis; it turns the fitted wrist frame most
    # about its z (the roll, from the ~2.6 cm index-middle MCP line)
    assert cal.measured["wrist_pos_jitter_m"] == pytest.approx([jitter] * 3, rel=0.1)
    rot = cal.measured["wrist_rot_jitter_rad"]
    assert rot[2] > 2 * max(rot[0], rot[1]) > 0
    assert cal.measured["frames"] == 600
    assert cal.noise.lag_frames == 0 and "lag_note" in cal.measured


def test_measure_no_noise_is_near_zero_and_lag_converts():
    cal = measure_frames(synthetic_frames(VisionNoise()), 30.0, detect_s_per_frame=0.05, control_hz=20.0)
    assert cal.noise.jitter_m < 1e-4  # only the smooth motion's residual
    assert max(cal.measured["wrist_rot_jitter_rad"]) < 1e-4 and max(cal.measured["wrist_pos_jitter_m"]) < 1e-5
    assert cal.noise.dropout_prob == 0.0
    assert cal.lag_s == pytest.approx(0.05 + 0.5 / 30.0, abs=1e-5)
    assert cal.noise.lag_frames == round((0.05 + 0.5 / 30.0) * 20.0)


def test_measure_bad_input():
    with pytest.raises(CalibrationError, match="hand is visible"):
        measure_frames([HandFrame(i, i / 30, None) for i in range(20)], 30.0)
    with pytest.raises(InvalidFieldError, match="odd"):
        measure_frames([], 30.0, window=6)
    with pytest.raises(InvalidFieldError, match="rate"):
        measure_frames([], -1.0)


def test_load_calibration_errors(tmp_path):
    with pytest.raises(CalibrationError, match="dexshare calibrate"):
        load_calibration(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"hello": 1}))
    with pytest.raises(CalibrationError, match="vision_noise"):
        load_calibration(bad)


def test_real_video_reproduces_the_committed_calibration(hand_video_file, hand_model_file):
    """Re-running the calibration on the real video gives the committed figures (all but the machine's lag).

    MediaPipe's landmarks differ slightly from one CPU to another (its XNNPACK kernels): between the machine the
    committed file was made on and an AMD EPYC one the measured jitters moved by up to 4 % and the fitted noise
    by up to 7 %. The tolerances are those, rounded up; a wrong window, unit or axis moves them by far more.
    """
    cal = calibrate_video(hand_video_file, model_path=str(hand_model_file))
    committed = load_calibration()
    for key in ("jitter_m", "dropout_prob", "depth_bias_m", "finger_jitter_m", "rigid_rot_rad", "rigid_pos_m"):
        assert getattr(cal.noise, key) == pytest.approx(committed["vision_noise"][key], rel=0.1, abs=2e-6)
    assert cal.measured["frames"] == committed["measured"]["frames"] == 621
    for key in ("wrist_rot_jitter_rad", "wrist_rot_jitter_camera_rad", "wrist_pos_jitter_m"):
        assert cal.measured[key] == pytest.approx(committed["measured"][key], rel=0.06, abs=2e-6)
    assert cal.source["sha256"] == committed["source"]["sha256"]
    # plausibility of what MediaPipe does on this video
    assert 2e-4 < cal.noise.jitter_m < 5e-3
    assert cal.measured["wrist_translation_jitter_m"][2] > cal.measured["wrist_translation_jitter_m"][0]  # depth
    assert 1e-3 < max(cal.measured["wrist_rot_jitter_rad"]) < 0.1


def test_cli_json_line(hand_video_file, hand_model_file, tmp_path):
    from dexshare.cli import main

    out = tmp_path / "cal.json"
    args = ["calibrate", "--video", str(hand_video_file), "--model", str(hand_model_file), "--max-frames", "60"]
    res = CliRunner().invoke(main, [*args, "--json", "--write", str(out)])
    assert res.exit_code == 0, res.output
    line = [s for s in res.output.splitlines() if s.startswith("{")][-1]
    data = json.loads(line)
    assert len(data["measured"]["wrist_rot_jitter_rad"]) == len(data["measured"]["wrist_pos_jitter_m"]) == 3
    assert data["measured"]["frames"] == 60 and set(data["vision_noise"]) == {
        "jitter_m",
        "dropout_prob",
        "depth_bias_m",
        "lag_frames",
        "finger_jitter_m",
        "rigid_rot_rad",
        "rigid_pos_m",
    }
    assert json.loads(out.read_text())["command"].startswith("dexshare calibrate --video")
    assert CALIBRATION_PATH.is_file()


def test_calibrated_noise_reproduces_the_measured_statistics():
    """A SyntheticHand with the committed noise measures back the real video's keypoint and wrist-frame jitter."""
    committed = load_calibration()["measured"]
    noise = calibrated_noise()
    assert noise.rigid_rot_rad != (0.0, 0.0, 0.0)  # MediaPipe's error is largely common to the hand
    m = measure_frames(synthetic_frames(noise, n=900, seed=4), 30.0).measured
    assert m["jitter_m"] == pytest.approx(committed["jitter_m"], rel=0.2)
    for key in ("wrist_rot_jitter_rad", "wrist_pos_jitter_m"):
        assert m[key] == pytest.approx(committed[key], rel=0.2), key
    # the independent (i.i.d.) model with the same keypoint jitter overstates the wrist roll about 3x
    iid = measure_frames(synthetic_frames(VisionNoise(jitter_m=committed["jitter_m"]), seed=4), 30.0).measured
    assert iid["wrist_rot_jitter_rad"][2] > 2.5 * committed["wrist_rot_jitter_rad"][2]


def test_fit_vision_noise_is_consistent_and_checks_input():
    rot, pos = [0.011, 0.025, 0.019], [0.0007, 0.0005, 0.0037]
    s_i, s_f, s_r, s_t, info = fit_vision_noise(0.00106, rot, pos)
    assert min(s_i, s_f, *s_r, *s_t) >= 0
    assert info["predicted_jitter_m"] == pytest.approx(0.00106, rel=1e-3)
    assert info["predicted_wrist_rot_jitter_rad"] == pytest.approx(rot, rel=1e-3)
    assert info["predicted_wrist_pos_jitter_m"] == pytest.approx(pos, rel=1e-3)
    with pytest.raises(InvalidFieldError, match="finite measures"):
        fit_vision_noise(0.001, [0.01, 0.02], pos)
    with pytest.raises(InvalidFieldError, match="three finite"):
        VisionNoise(rigid_rot_rad=(0.01, -1.0, 0.0))
    with pytest.raises(InvalidFieldError, match="finger_jitter_m"):
        VisionNoise(finger_jitter_m=float("nan"))


def test_old_calibration_files_still_load(tmp_path):
    old = load_calibration()
    for key in ("finger_jitter_m", "rigid_rot_rad", "rigid_pos_m"):
        old["vision_noise"].pop(key)
    path = tmp_path / "old.json"
    path.write_text(json.dumps(old))
    noise = calibrated_noise(path=path)
    assert noise.rigid_rot_rad == (0.0, 0.0, 0.0) and noise.jitter_m == old["vision_noise"]["jitter_m"]
