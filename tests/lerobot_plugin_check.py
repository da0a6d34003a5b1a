"""Checks of dexshare's LeRobot plugins with the real lerobot, run in ``.venv-lerobot`` (make test-lerobot).

    .venv-lerobot/bin/python tests/lerobot_plugin_check.py load ROOT REPO_ID
    .venv-lerobot/bin/python tests/lerobot_plugin_check.py devices VIDEO MODEL WORKDIR

``load``: lerobot's ``LeRobotDatasetMetadata`` and ``LeRobotDataset`` open a dataset written by ``lerobot-record``;
every frame's per-frame columns are read through lerobot (``hf_dataset``, as ``__getitem__`` does before it
decodes videos), and every camera video is decoded with PyAV (lerobot's encoder library) and must hold one frame
per dataset frame, of the declared shape. ``LeRobotDataset.__getitem__`` itself needs a video decoder (torchcodec
with FFmpeg, or torchvision's video ops) that the CPU torch 2.13 environment lacks: tried, reported, not failed.

``devices``: the robot and the teleoperator built by lerobot's own factories from their registered type names;
every bad input raises its named error at ``connect()``; γ = 0 with an agent gives the actions without an agent
bit for bit (the real video, the simulated robot stepping); a lost hand holds; a change of γ ramps.

Each prints one JSON line; exits non-zero on a failed check.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def load(root: str, repo_id: str) -> dict[str, Any]:
    import av
    import numpy as np
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    ds = LeRobotDataset(repo_id, root=root, download_videos=False)
    assert ds.num_episodes == meta.total_episodes > 0, (ds.num_episodes, meta.total_episodes)
    assert len(ds) == meta.total_frames > 0
    rows = ds.hf_dataset.with_format(None)[:]
    state = np.asarray(rows["observation.state"], dtype=np.float32)
    action = np.asarray(rows["action"], dtype=np.float32)
    assert state.shape == (len(ds), meta.features["observation.state"]["shape"][0]), state.shape
    assert action.shape == (len(ds), meta.features["action"]["shape"][0]), action.shape
    assert np.all(np.isfinite(state)) and np.all(np.isfinite(action))
    videos = {}
    for key in meta.video_keys:
        h, w, c = meta.features[key]["shape"]
        frames = 0
        for ep in range(meta.total_episodes):
            path = Path(root) / meta.get_video_file_path(ep, key)
            with av.open(str(path)) as container:
                n = sum(1 for f in container.decode(video=0) if f.height == h and f.width == w)
            frames = max(frames, n)  # episodes share a file: the file holds them all
        videos[key] = {"shape": [h, w, c], "decoded_frames": frames}
        assert frames == len(ds), (key, frames, len(ds))
    try:
        ds[0]
        getitem = "ok"
    except Exception as exc:  # the environment's video decoder; see the module docstring
        getitem = f"{type(exc).__name__}: {str(exc)[:120]}"
    return {
        "ok": True,
        "codebase_version": meta.info["codebase_version"],
        "episodes": ds.num_episodes,
        "frames": len(ds),
        "robot_type": meta.robot_type,
        "features": sorted(meta.features),
        "videos": videos,
        "getitem": getitem,
        "action_first": action[0].tolist(),
    }


def _expect(errors: dict[str, str], name: str, error: type, fn: Any, *must: str) -> None:
    try:
        fn()
    except error as exc:
        missing = [m for m in must if m not in str(exc)]
        errors[name] = "ok" if not missing else f"message lacks {missing}: {exc}"
        return
    except Exception as exc:
        errors[name] = f"raised {type(exc).__name__} instead of {error.__name__}: {exc}"
        return
    errors[name] = f"did not raise {error.__name__}"


def devices(video: str, model: str, workdir: str) -> dict[str, Any]:
    import cv2
    import numpy as np
    from lerobot.robots import make_robot_from_config
    from lerobot.teleoperators import make_teleoperator_from_config
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()  # what lerobot-record does: the plugins register their type names
    from lerobot.robots.config import RobotConfig
    from lerobot.teleoperators.config import TeleoperatorConfig

    from dexshare import errors as E
    from dexshare.agents import BCAgent, BCConfig

    work = Path(workdir)
    robot_cls = RobotConfig.get_choice_class("dexshare_sim")
    teleop_cls = TeleoperatorConfig.get_choice_class("dexshare_hand")

    def robot(**kw: Any) -> Any:
        return make_robot_from_config(robot_cls(episode_time_s=1000.0, reset_time_s=0.0, **kw))

    def teleop(**kw: Any) -> Any:
        kw.setdefault("source", video)
        return make_teleoperator_from_config(teleop_cls(model=model, **kw))

    rng = np.random.default_rng(0)
    agents = {}
    for task, (s, d) in {"gripper_drawer": (16, 7), "gripper_push_cube": (20, 7)}.items():
        agent = BCAgent(BCConfig(hidden=32, steps=50, seed=0))
        agent.fit(rng.normal(size=(64, s)), rng.normal(scale=0.01, size=(64, d)))
        agents[task] = agent.save(work / f"agent-{task}")

    errors: dict[str, str] = {}
    with_robot = robot(task="gripper_drawer")
    with_robot.connect()
    try:
        _expect(errors, "unknown robot", E.UnknownRobotError, lambda: teleop(robot="no_such_robot").connect(),
                "panda_gripper", "allegro_right")  # fmt: skip
        missing = str(work / "missing.mp4")
        _expect(errors, "source does not open", E.VideoSourceError,
                lambda: teleop(robot="panda_gripper", source=missing).connect(), "valid sources")  # fmt: skip
        _expect(errors, "action features", E.ActionFeaturesMismatchError,
                lambda: teleop(robot="allegro_right").connect(), "panda_gripper")  # fmt: skip
        _expect(errors, "agent for another task", E.AgentTaskMismatchError,
                lambda: teleop(robot="panda_gripper", agent=str(agents["gripper_push_cube"]), gamma="0.5").connect(),
                "gripper_push_cube")  # fmt: skip
        _expect(errors, "gamma above 1", E.InvalidGammaError,
                lambda: teleop(robot="panda_gripper", agent=str(agents["gripper_drawer"]), gamma="1.5").connect(),
                "[0, 1]")  # fmt: skip
        _expect(errors, "gamma below 0", E.InvalidGammaError,
                lambda: teleop(robot="panda_gripper", agent=str(agents["gripper_drawer"]), gamma="-0.1").connect(),
                "[0, 1]")  # fmt: skip
        _expect(errors, "gamma without agent", E.AgentRequiredError,
                lambda: teleop(robot="panda_gripper", gamma="0.5").connect(), "gamma 0")  # fmt: skip
        untouched = with_robot.get_observation()
    finally:
        with_robot.disconnect()
    _expect(errors, "unknown task", E.UnknownTaskError, lambda: robot(task="no_such_task"), "gripper_drawer")
    _expect(errors, "unknown camera", E.UnknownChoiceError,
            lambda: robot(task="gripper_drawer", camera_names=["no_such_camera"]).connect(), "front")  # fmt: skip
    state0 = robot(task="gripper_drawer")
    state0.connect()
    fresh = state0.get_observation()
    state0.disconnect()
    errors["no motion before the errors"] = (
        "ok" if all(untouched[k] == fresh[k] for k in state0.state_names) else "the robot moved"
    )

    # Episodes: the scripted expert, through the robot's own interface, solves the task; then actions are
    # ignored (hold_on_success); the recorder's clock ends the episode, the reset time ignores actions, and the
    # next episode starts from the next seed's reset.
    r = make_robot_from_config(robot_cls(task="gripper_drawer", camera_names=[], episode_time_s=30.0,
                                         reset_time_s=0.3))  # fmt: skip
    r.connect()
    expert = r.task.make_expert()
    steps = 0
    while not r.success and steps < 400:
        obs = r.get_observation()
        vec = np.array([obs[k] for k in r.state_names])
        r.send_action(dict(zip(r.action_names, expert.act(vec, r._info), strict=True)))
        steps += 1
    solved = r.success
    before = r.get_observation()
    r.send_action(dict(zip(r.action_names, [0.03, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], strict=True)))
    held_still = r.get_observation() == before
    import time as _time

    r.episode_time_s, r._t0 = 0.05, _time.monotonic()  # the recorder's clock: the episode ends in 50 ms
    _time.sleep(0.06)
    in_reset = r.get_observation()
    r.send_action(dict(zip(r.action_names, [0.03, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], strict=True)))
    reset_ignores = r.get_observation() == in_reset
    _time.sleep(0.35)
    r.get_observation()
    episodes_ok = [e["success"] for e in r.episodes] == [True] and r._episode == 1 and not r.success
    r.disconnect()

    # γ = 0 with an agent: the same actions as without one, bit for bit, the robot stepping each.
    n = 45

    def run(**kw: Any) -> tuple[list[list[float]], list[dict[str, Any]]]:
        r = robot(task="gripper_drawer")
        t = teleop(robot="panda_gripper", **kw)
        r.connect()
        t.connect()
        actions, infos = [], []
        try:
            for _ in range(n):
                r.get_observation()
                a = t.get_action()
                r.send_action(a)
                actions.append([a[k] for k in t.action_names])
                infos.append(a.info)
        finally:
            t.disconnect()
            r.disconnect()
        return actions, infos

    plain, _ = run()
    gamma0, _ = run(agent=str(agents["gripper_drawer"]), gamma="0")
    same = np.array_equal(np.array(plain), np.array(gamma0))
    shared, sinfo = run(agent=str(agents["gripper_drawer"]), gamma="1", gamma_rate=6.0)
    g = [i["gamma"] for i in sinfo]
    ramp = float(np.max(np.diff([0.0, *g])))

    # A lost hand: blank images in the middle of a folder of the video's frames hold the last command.
    folder = work / "frames"
    folder.mkdir()
    cap = cv2.VideoCapture(video)
    for i in range(30):
        ok, bgr = cap.read()
        assert ok
        cv2.imwrite(str(folder / f"{i:04d}.png"), np.zeros_like(bgr) if 12 <= i < 20 else bgr)
    cap.release()
    t = teleop(robot="panda_gripper", source=str(folder))
    t.connect()
    held = [t.get_action() for _ in range(32)]
    t.disconnect()
    lost = [a for a in held[12:20]]
    hold_ok = all(a.info["held"] and a.info.get("tracking_lost") for a in lost) and all(
        [a[k] for k in t.action_names[:6]] == [0.0] * 6 and a["width"] == held[11]["width"] for a in lost
    )
    ended = held[30].info.get("source_ended") and held[31].info.get("source_ended")
    checks = (same, hold_ok, bool(ended), ramp <= 0.2 + 1e-9, solved, held_still, reset_ignores, episodes_ok)
    return {
        "ok": all(v == "ok" for v in errors.values()) and all(checks),
        "expert_solves_through_robot": bool(solved),
        "expert_steps": steps,
        "holds_on_success": bool(held_still),
        "reset_time_ignores_actions": bool(reset_ignores),
        "episode_clock": bool(episodes_ok),
        "errors": errors,
        "gamma0_bit_for_bit": bool(same),
        "frames_compared": n,
        "shared_gamma_max": max(g),
        "shared_gamma_largest_step": ramp,
        "shared_differs": not np.array_equal(np.array(plain), np.array(shared)),
        "lost_hand_holds": bool(hold_ok),
        "source_end_holds": bool(ended),
    }


def main(argv: list[str]) -> int:
    if argv[:1] == ["load"] and len(argv) == 3:
        out = load(argv[1], argv[2])
    elif argv[:1] == ["devices"] and len(argv) == 4:
        out = devices(argv[1], argv[2], argv[3])
    else:
        print(__doc__, file=sys.stderr)
        return 2
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
