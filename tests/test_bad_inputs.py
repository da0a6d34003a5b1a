"""Bad inputs, table-driven: every row is an input (a CLI command line or a Python API call) and the named
:class:`~dexshare.errors.DexshareError` it must raise, never a raw traceback or a silent result.

A CLI row passes when the command exits with code 1 and prints ``Error: <ErrorClass>: ...`` where
``<ErrorClass>`` is the expected class or a subclass of it (or, for a row expecting ``click.UsageError``, when
click itself rejects the argument: exit code 2 and ``Error: Invalid value``). ``{name}`` in a command line is
replaced by the path of the bad file ``name`` of the ``bad`` fixture. Inputs are small: no row trains or estimates.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click
import numpy as np
import pytest
from click.testing import CliRunner

import dexshare.errors as E
from dexshare.cli import main

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
KEYPOINTS = SHARED / "data" / "human_joint_right.npy"
VIDEO = SHARED / "data" / "human_hand_video.mp4"
READ_ONLY = Path("/sys/dexshare-bad-input")  # refused even to root, unlike a chmod 555 folder


def _right_hand() -> np.ndarray:
    from dexshare.hand.synthetic import SyntheticHand, pose_q

    return SyntheticHand().clean_keypoints(pose_q("power")).positions.copy()


def _left_geometry() -> np.ndarray:
    p = _right_hand()
    p[:, 1] *= -1.0  # the mirror image of a right hand is a left hand
    return p


@pytest.fixture(scope="module")
def bad(tmp_path_factory) -> dict[str, Path]:
    """Bad files and folders, one of each kind the table uses."""
    root = tmp_path_factory.mktemp("bad")
    files: dict[str, Path] = {}

    def put(name: str, path: Path) -> None:
        files[name] = path

    text = root / "notes.task"
    text.write_text("not a model\n")
    put("text_task", text)
    empty = root / "empty.task"
    empty.write_bytes(b"")
    put("empty_task", empty)
    wrong_zip = root / "other.task"
    with zipfile.ZipFile(wrong_zip, "w") as z:
        z.writestr("readme.txt", "a zip, but no landmarker models")
    put("wrong_zip", wrong_zip)
    put("folder", root)
    fifo = root / "pipe.npy"
    os.mkfifo(fifo)
    put("fifo", fifo)
    fifo_video = root / "pipe.mp4"
    os.mkfifo(fifo_video)
    put("fifo_video", fifo_video)
    link = root / "broken.mp4"
    link.symlink_to(root / "gone.mp4")
    put("broken_link", link)
    put("missing", root / "missing.npy")
    put("missing_dir", root / "no" / "such" / "place")
    hand = _right_hand()
    frames = np.repeat(hand[None], 4, axis=0)
    for name, arr in {
        "mm_npy": frames * 1000.0,
        "cm_npy": frames * 100.0,
        "left_npy": np.repeat(_left_geometry()[None], 4, axis=0),
        "shape_npy": np.zeros((3, 20, 3)),
        "inf_npy": np.where(np.arange(frames.size).reshape(frames.shape) == 7, np.inf, frames),
        "good_npy": frames,
    }.items():
        np.save(root / f"{name}.npy", arr)
        put(name, root / f"{name}.npy")
    not_npy = root / "text.npy"
    not_npy.write_text("hello")
    put("not_npy", not_npy)
    a_file = root / "a_file"
    a_file.write_text("x")
    put("a_file", a_file)
    put("under_file", a_file / "out.parquet")
    occupied = root / "occupied"
    occupied.mkdir()
    (occupied / "keep.txt").write_text("mine")
    put("occupied", occupied)
    put("read_only", READ_ONLY / "out.parquet")
    put("read_only_dir", READ_ONLY / "ckpt")
    put("video", VIDEO)
    _checkpoints(root, files)
    return files


def _checkpoints(root: Path, files: dict[str, Path]) -> None:
    """A good checkpoint, one with NaN / inf weights, a mixed one (config of one save, weights of another)..."""
    import torch

    from dexshare.agents import BCAgent, BCConfig

    rng = np.random.default_rng(0)
    s, a, ends = rng.normal(size=(20, 3)), rng.normal(size=(20, 2)), np.array([20])
    agents = []
    for seed in (0, 1):
        agent = BCAgent(BCConfig(steps=2, hidden=8, batch_size=8, seed=seed))
        agent.fit(s, a, ends)
        agents.append(agent)
    files["ckpt"] = agents[0].save(root / "ckpt")
    agents[1].save(root / "ckpt_b")
    mixed = root / "ckpt_mixed"
    agents[0].save(mixed)
    (mixed / "model.safetensors").write_bytes((root / "ckpt_b" / "model.safetensors").read_bytes())
    files["ckpt_mixed"] = mixed
    truncated = agents[0].save(root / "ckpt_truncated")
    data = (truncated / "model.safetensors").read_bytes()
    (truncated / "model.safetensors").write_bytes(data[: len(data) // 2])
    files["ckpt_truncated"] = truncated
    no_weights = agents[0].save(root / "ckpt_no_weights")
    (no_weights / "model.safetensors").unlink()
    files["ckpt_no_weights"] = no_weights
    for name, value in (("ckpt_nan", float("nan")), ("ckpt_inf", float("inf"))):
        agent = BCAgent(BCConfig(steps=2, hidden=8, batch_size=8))
        agent.fit(s, a, ends)
        with torch.no_grad():
            next(iter(agent._net.parameters())).view(-1)[0] = value
        files[name] = agent.save(root / name)
    garbage = root / "ckpt_garbage"
    garbage.mkdir()
    (garbage / "config.json").write_text("{not json")
    files["ckpt_garbage"] = garbage
    future = agents[0].save(root / "ckpt_future")
    meta = json.loads((future / "config.json").read_text())
    meta["format_version"] = 99
    (future / "config.json").write_text(json.dumps(meta))
    files["ckpt_future"] = future
    files["agent"] = agents[0]  # type: ignore[assignment]
    files["dataset_dir"] = root / "empty_dataset_dir"
    files["dataset_dir"].mkdir()


# ------------------------------------------------------------------------------------------------ the CLI table
R = ["retarget", "{good_npy}", "--robot", "allegro_right", "--no-progress", "--out"]
CLI: list[tuple[str, list[str], type[Exception]]] = [
    # the hand model
    ("retarget-model-text", ["retarget", "{video}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                             "--model", "{text_task}"], E.HandModelFormatError),
    ("retarget-model-empty", ["retarget", "{video}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                              "--model", "{empty_task}"], E.HandModelFormatError),
    ("retarget-model-wrong-zip", ["retarget", "{video}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                                  "--model", "{wrong_zip}"], E.HandModelFormatError),
    ("retarget-model-folder", ["retarget", "{video}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                               "--model", "{folder}"], E.HandModelFormatError),
    ("retarget-model-missing", ["retarget", "{video}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                                "--model", "{missing}"], E.HandModelNotFoundError),
    ("models-path-text", ["models", "path", "--model", "{text_task}"], E.HandModelFormatError),
    ("models-path-wrong-zip", ["models", "path", "--model", "{wrong_zip}"], E.HandModelFormatError),
    # sources
    ("retarget-fifo-npy", ["retarget", "{fifo}", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.VideoSourceError),
    ("retarget-fifo-video", ["retarget", "{fifo_video}", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.VideoSourceError),
    ("retarget-dev-zero", ["retarget", "/dev/zero", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.VideoSourceError),
    ("retarget-broken-link", ["retarget", "{broken_link}", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.VideoSourceError),
    ("retarget-missing-npy", ["retarget", "{missing}", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.VideoSourceError),
    ("retarget-text-npy", ["retarget", "{not_npy}", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.VideoSourceError),
    ("retarget-npy-shape", ["retarget", "{shape_npy}", "--robot", "allegro_right", "--out", "{folder}/o.parquet"],
     E.InvalidKeypointsError),
    ("retarget-npy-inf", ["retarget", "{inf_npy}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                          "--no-progress"], E.InvalidKeypointsError),
    # keypoints that are no right hand in metres
    ("retarget-millimetres", ["retarget", "{mm_npy}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                              "--no-progress"], E.KeypointScaleError),
    ("retarget-centimetres", ["retarget", "{cm_npy}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                              "--no-progress"], E.KeypointScaleError),
    ("retarget-left-as-right", ["retarget", "{left_npy}", "--robot", "allegro_right", "--out", "{folder}/o.parquet",
                                "--no-progress"], E.GeometricHandednessError),
    ("retarget-right-as-left", ["retarget", "{good_npy}", "--robot", "allegro_left", "--side", "left", "--out",
                                "{folder}/o.parquet", "--no-progress"], E.GeometricHandednessError),
    ("retarget-right-for-left-robot", ["retarget", "{good_npy}", "--robot", "allegro_left", "--out",
                                       "{folder}/o.parquet", "--no-progress"], E.HandednessError),
    # arguments
    ("retarget-max-frames-negative", [*R, "{folder}/o.parquet", "--max-frames", "-3"], E.InvalidFieldError),
    ("retarget-max-frames-minus-one", [*R, "{folder}/o.parquet", "--max-frames", "-1"], E.InvalidFieldError),
    ("retarget-batch-zero", [*R, "{folder}/o.parquet", "--batch", "0"], E.InvalidFieldError),
    ("retarget-fps-zero", [*R, "{folder}/o.parquet", "--fps", "0"], E.InvalidFieldError),
    ("retarget-fps-negative", [*R, "{folder}/o.parquet", "--fps", "-30"], E.InvalidFieldError),
    ("retarget-fps-nan", [*R, "{folder}/o.parquet", "--fps", "nan"], E.InvalidFieldError),
    ("retarget-unknown-robot", ["retarget", "{good_npy}", "--robot", "nobot", "--out", "{folder}/o.parquet"],
     E.UnknownRobotError),
    ("retarget-unknown-method", [*R, "{folder}/o.parquet", "--method", "bogus"], E.UnknownChoiceError),
    # outputs
    ("retarget-out-read-only", [*R, "{read_only}"], E.OutputNotWritableError),
    ("retarget-out-under-a-file", [*R, "{under_file}"], E.OutputNotWritableError),
    ("retarget-out-is-a-folder", [*R, "{folder}"], click.UsageError),
    ("autonomy-episodes-zero", ["bench", "autonomy", "--episodes", "0"], E.InvalidFieldError),
    ("autonomy-eval-episodes-zero", ["bench", "autonomy", "--eval-episodes", "0"], E.InvalidFieldError),
    ("autonomy-train-steps-negative", ["bench", "autonomy", "--train-steps", "-1"], E.InvalidFieldError),
    ("autonomy-smoothing-even", ["bench", "autonomy", "--action-smoothing", "0,4"], E.InvalidFieldError),
    ("study-smoothing-even", ["study", "--action-smoothing", "4", "--out", "{folder}/st"], E.InvalidFieldError),
    ("autonomy-idle-window-one", ["bench", "autonomy", "--idle-window", "1"], E.InvalidFieldError),
    ("autonomy-unknown-source", ["bench", "autonomy", "--sources", "telepathy"], E.UnknownChoiceError),
    ("autonomy-holdout-negative", ["bench", "autonomy", "--holdout-episodes", "-1"], E.InvalidFieldError),
    ("autonomy-unknown-skill", ["bench", "autonomy", "--sources", "human", "--skill", "wizard"], E.UnknownChoiceError),
    ("study-idle-window-one", ["study", "--idle-window", "1", "--out", "{folder}/st"], E.InvalidFieldError),
    ("train-steps-negative", ["train", "--dataset", "{dataset_dir}", "--out", "{folder}/t", "--steps", "-5"],
     E.InvalidFieldError),
    ("train-out-read-only", ["train", "--dataset", "{dataset_dir}", "--out", "{read_only_dir}"],
     E.OutputNotWritableError),
    ("train-out-occupied", ["train", "--dataset", "{dataset_dir}", "--out", "{occupied}"], E.CheckpointError),
    ("train-out-under-a-file", ["train", "--dataset", "{dataset_dir}", "--out", "{a_file}/ckpt"],
     E.OutputNotWritableError),
    # checkpoints given to the CLI
    ("teleop-agent-nan", ["teleop", "--source", "{video}", "--agent", "{ckpt_nan}", "--gamma", "0.5", "--no-viewer",
                          "--no-stdin", "--out", "{folder}/tele"], E.CheckpointCorruptError),
    ("teleop-agent-mixed", ["teleop", "--source", "{video}", "--agent", "{ckpt_mixed}", "--gamma", "0.5",
                            "--no-viewer", "--no-stdin", "--out", "{folder}/tele"], E.CheckpointCorruptError),
    ("teleop-dev-zero", ["teleop", "--source", "/dev/zero", "--no-viewer", "--no-stdin", "--out", "{folder}/tele"],
     E.VideoSourceError),
    ("teleop-fifo", ["teleop", "--source", "{fifo_video}", "--no-viewer", "--no-stdin", "--out", "{folder}/tele"],
     E.VideoSourceError),
    ("teleop-model-text", ["teleop", "--source", "{video}", "--model", "{text_task}", "--no-viewer", "--no-stdin",
                           "--out", "{folder}/tele"], E.HandModelFormatError),
]  # fmt: skip

_ERROR_LINE = re.compile(r"^Error: (\w+): ", re.MULTILINE)


@pytest.mark.parametrize(("args", "expected"), [(a, e) for _, a, e in CLI], ids=[i for i, _, _ in CLI])
def test_cli_bad_input_names_its_error(bad, args, expected):
    if any("{video}" in a for a in args) and not VIDEO.is_file():
        pytest.skip(f"needs {VIDEO}")
    if any("read_only" in a for a in args) and not READ_ONLY.parent.is_dir():
        pytest.skip("needs a read-only /sys")
    argv = [a.format(**{k: str(v) for k, v in bad.items()}) for a in args]
    result = CliRunner().invoke(main, argv)
    if expected is click.UsageError:
        assert result.exit_code == 2 and "Error: Invalid value" in result.output, result.output
        return
    assert result.exit_code == 1 and isinstance(result.exception, SystemExit), (result.exception, result.output)
    found = _ERROR_LINE.search(result.output)
    assert found, result.output
    cls = getattr(E, found.group(1), None)
    assert isinstance(cls, type) and issubclass(cls, expected), result.output
    assert not any(p.name.endswith(".partial") for p in bad["folder"].iterdir())


# ------------------------------------------------------------------------------------------------ the API table
def _retarget(points: Any, robot: str = "allegro_right", **kw: Any) -> Any:
    from dexshare.hand import HandKeypoints
    from dexshare.retarget import load_retargeter

    rt = load_retargeter(robot)
    return rt.retarget(points if isinstance(points, HandKeypoints) else HandKeypoints(points, **kw))


def _geometry(points: Any, side: str = "right") -> Any:
    from dexshare.hand import HandKeypoints
    from dexshare.hand.keypoints import check_hand_geometry

    return check_hand_geometry(HandKeypoints(points, side=side))  # type: ignore[arg-type]


def _pipeline_step(points: np.ndarray) -> Any:
    from dexshare.hand import HandKeypoints
    from dexshare.hand.estimator import HandFrame
    from dexshare.retarget import load_retargeter
    from dexshare.retarget.pipeline import RetargetPipeline

    pipe = RetargetPipeline(load_retargeter("allegro_right"))
    return pipe.step(HandFrame(0, 0.0, HandKeypoints(points)))


def _find_model(path: Path) -> Any:
    from dexshare.hand.model_bundle import find_hand_model

    return find_hand_model(path)


def _env_model(path: Path) -> Any:
    from dexshare.hand.model_bundle import HAND_MODEL_ENV, find_hand_model

    old = os.environ.get(HAND_MODEL_ENV)
    os.environ[HAND_MODEL_ENV] = str(path)
    try:
        return find_hand_model()
    finally:
        if old is None:
            del os.environ[HAND_MODEL_ENV]
        else:
            os.environ[HAND_MODEL_ENV] = old


def _estimator(model: Path, source: Any = None) -> Any:
    from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator

    return MediaPipeHandEstimator(source, model_path=str(model))


def _classify(source: Any) -> Any:
    from dexshare.hand.sources import classify_source

    return classify_source(source)


def _load(path: Path) -> Any:
    from dexshare.agents import load_agent

    return load_agent(path)


def _reset(seed: Any) -> Any:
    from dexshare.sim import make

    task = make("gripper_drawer")
    try:
        return task.reset(seed=seed)
    finally:
        task.close()


def _bc_config(**kw: Any) -> Any:
    from dexshare.agents import BCConfig

    return BCConfig(**kw)


def _teleop_config(**kw: Any) -> Any:
    from dexshare.teleop import TeleopConfig

    return TeleopConfig(**kw)


def _collinear() -> np.ndarray:
    return np.outer(np.linspace(0.0, 0.2, 21), [0.0, 0.3, 1.0])


API: list[tuple[str, Callable[[dict[str, Any]], Any], type[E.DexshareError]]] = [
    # the hand model
    ("find-model-text", lambda b: _find_model(b["text_task"]), E.HandModelFormatError),
    ("find-model-empty", lambda b: _find_model(b["empty_task"]), E.HandModelFormatError),
    ("find-model-wrong-zip", lambda b: _find_model(b["wrong_zip"]), E.HandModelFormatError),
    ("find-model-folder", lambda b: _find_model(b["folder"]), E.HandModelFormatError),
    ("find-model-missing", lambda b: _find_model(b["missing"]), E.HandModelNotFoundError),
    ("env-model-text", lambda b: _env_model(b["text_task"]), E.HandModelFormatError),
    ("estimator-model-text", lambda b: _estimator(b["text_task"]), E.HandModelFormatError),
    ("estimator-model-wrong-zip", lambda b: _estimator(b["wrong_zip"]), E.HandModelFormatError),
    # sources
    ("source-fifo", lambda b: _classify(b["fifo_video"]), E.VideoSourceError),
    ("source-dev-zero", lambda b: _classify("/dev/zero"), E.VideoSourceError),
    ("source-broken-link", lambda b: _classify(b["broken_link"]), E.VideoSourceError),
    ("source-missing", lambda b: _classify(b["missing"]), E.VideoSourceError),
    ("source-bool", lambda b: _classify(True), E.VideoSourceError),
    # keypoints
    ("geometry-zeros", lambda b: _geometry(np.zeros((21, 3))), E.DegenerateKeypointsError),
    ("geometry-collinear", lambda b: _geometry(_collinear()), E.DegenerateKeypointsError),
    ("geometry-one-point", lambda b: _geometry(np.full((21, 3), 0.3)), E.DegenerateKeypointsError),
    ("geometry-millimetres", lambda b: _geometry(_right_hand() * 1000.0), E.KeypointScaleError),
    ("geometry-too-small", lambda b: _geometry(_right_hand() * 0.01), E.KeypointScaleError),
    ("geometry-left-as-right", lambda b: _geometry(_left_geometry()), E.GeometricHandednessError),
    ("geometry-right-as-left", lambda b: _geometry(_right_hand(), "left"), E.GeometricHandednessError),
    ("retarget-zeros", lambda b: _retarget(np.zeros((21, 3))), E.DegenerateKeypointsError),
    ("retarget-collinear", lambda b: _retarget(_collinear(), frame="camera"), E.DegenerateKeypointsError),
    ("retarget-millimetres", lambda b: _retarget(_right_hand() * 1000.0), E.KeypointScaleError),
    ("retarget-left-as-right", lambda b: _retarget(_left_geometry()), E.GeometricHandednessError),
    ("retarget-left-robot-right-hand", lambda b: _retarget(_right_hand(), "allegro_left"), E.HandednessError),
    ("retarget-nan", lambda b: _retarget(np.full((21, 3), np.nan)), E.InvalidKeypointsError),
    ("retarget-shape", lambda b: _retarget(np.zeros((20, 3))), E.InvalidKeypointsError),
    ("pipeline-millimetres", lambda b: _pipeline_step(_right_hand() * 1000.0), E.KeypointScaleError),
    ("pipeline-left-as-right", lambda b: _pipeline_step(_left_geometry()), E.GeometricHandednessError),
    # checkpoints
    ("load-a-file", lambda b: _load(b["a_file"]), E.CheckpointError),
    ("load-a-weights-file", lambda b: _load(b["ckpt"] / "model.safetensors"), E.CheckpointError),
    ("load-missing", lambda b: _load(b["missing_dir"]), E.CheckpointError),
    ("load-nan-weights", lambda b: _load(b["ckpt_nan"]), E.CheckpointCorruptError),
    ("load-inf-weights", lambda b: _load(b["ckpt_inf"]), E.CheckpointCorruptError),
    ("load-mixed", lambda b: _load(b["ckpt_mixed"]), E.CheckpointCorruptError),
    ("load-truncated", lambda b: _load(b["ckpt_truncated"]), E.CheckpointCorruptError),
    ("load-no-weights", lambda b: _load(b["ckpt_no_weights"]), E.CheckpointError),
    ("load-garbage-config", lambda b: _load(b["ckpt_garbage"]), E.CheckpointError),
    ("load-future-format", lambda b: _load(b["ckpt_future"]), E.CheckpointError),
    ("save-onto-a-file", lambda b: b["agent"].save(b["a_file"]), E.CheckpointError),
    ("save-into-foreign-folder", lambda b: b["agent"].save(b["occupied"]), E.CheckpointError),
    ("save-under-a-file", lambda b: b["agent"].save(b["a_file"] / "ckpt"), E.OutputNotWritableError),
    ("save-read-only", lambda b: b["agent"].save(READ_ONLY / "ckpt"), E.OutputNotWritableError),
    ("config-steps-negative", lambda b: _bc_config(steps=-5), E.InvalidFieldError),
    ("config-steps-zero", lambda b: _bc_config(steps=0), E.InvalidFieldError),
    # tasks
    ("reset-seed-negative", lambda b: _reset(-1), E.InvalidSeedError),
    ("reset-seed-float", lambda b: _reset(1.5), E.InvalidSeedError),
    ("reset-seed-text", lambda b: _reset("3"), E.InvalidSeedError),
    ("reset-seed-bool", lambda b: _reset(True), E.InvalidSeedError),
    # teleop
    ("teleop-max-frames-zero", lambda b: _teleop_config(max_frames=0), E.InvalidFieldError),
    ("teleop-view-every-zero", lambda b: _teleop_config(view_every=0), E.InvalidFieldError),
]  # fmt: skip


@pytest.mark.parametrize(("call", "expected"), [(c, e) for _, c, e in API], ids=[i for i, _, _ in API])
def test_api_bad_input_raises_its_named_error(bad, call, expected):
    if expected is E.OutputNotWritableError and "read-only" in str(call) and not READ_ONLY.parent.is_dir():
        pytest.skip("needs a read-only /sys")
    with pytest.raises(expected) as info:
        call(bad)
    assert str(info.value)  # a message, not an empty error


def test_the_table_is_large_enough():
    assert len(CLI) + len(API) >= 90


# ---------------------------------------------------------------------------------- flagged, not silent
def test_degenerate_frames_are_held_and_flagged_in_the_parquet(tmp_path):
    """All-zero keypoints are no hand: held, not retargeted, and the output says so in its own column."""
    import pyarrow.parquet as pq

    frames = np.repeat(_right_hand()[None], 6, axis=0)
    frames[2:4] = 0.0
    src = tmp_path / "kp.npy"
    np.save(src, frames)
    out = tmp_path / "o.parquet"
    result = CliRunner().invoke(main, ["retarget", str(src), "--robot", "allegro_right", "--out", str(out),
                                       "--no-progress", "--json"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads(result.output.strip().splitlines()[-1])["degenerate"] == 2
    table = pq.read_table(out).to_pydict()
    assert table["degenerate"] == [False, False, True, True, False, False]
    assert table["detected"] == [True, True, False, False, True, True]
    assert table["keypoints"][2] is None and table["q"][2] == table["q"][1]  # the command is held
