import json

import click
import numpy as np
import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.stats import wilson_interval


def _walk(group: click.Group, ctx: click.Context, prefix: list[str]):
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        yield [*prefix, name], cmd
        if isinstance(cmd, click.Group):
            yield from _walk(cmd, click.Context(cmd, parent=ctx), [*prefix, name])


def test_every_subcommand_has_help():
    runner = CliRunner()
    ctx = click.Context(main)
    seen = 0
    for path, cmd in _walk(main, ctx, []):
        result = runner.invoke(main, [*path, "--help"])
        assert result.exit_code == 0, (path, result.output)
        assert "Usage:" in result.output and (cmd.help or "").split("\n")[0][:20] in result.output
        seen += 1
    assert seen >= 4


def test_demo_runs_end_to_end():
    result = CliRunner().invoke(main, ["demo", "--retarget-only", "--json", "--frames", "5"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output.strip().splitlines()[-1])
    assert {r["name"] for r in data["robots"]} >= {"allegro_right", "panda_gripper", "human_hand"}
    rows = {(r["robot"], r["method"]): r for r in data["retargeting"]}
    assert all(r["joint_limit_violations"] == 0 for r in rows.values())
    assert rows["human_hand", "vector"]["tip_error_mean_mm"] < 1.0  # the human model follows itself
    # DexPilot closes the Allegro's thumb on its index when the human pinches; the vector method does not.
    dex, vec = rows["allegro_right", "dexpilot"]["thumb_index_mm"], rows["allegro_right", "vector"]["thumb_index_mm"]
    assert dex["pinch"] < 0.3 * dex["open"] and dex["pinch"] < vec["pinch"]
    width = rows["panda_gripper", "gripper"]["width_mm"]
    assert width["open"] > width["power"] > width["pinch"] >= 0


def test_bench_fk_json():
    result = CliRunner().invoke(main, ["bench", "fk", "--robot", "allegro_right", "--samples", "50", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads(result.output)["results"][0]
    assert row["max_pin_vs_yourdfpy_m"] < 1e-6 and row["ms_per_fk"] > 0


def test_unknown_robot_is_a_clean_cli_error():
    result = CliRunner().invoke(main, ["bench", "fk", "--robot", "nope", "--samples", "1"])
    assert result.exit_code != 0 and "UnknownRobotError" in result.output and "allegro_right" in result.output


def test_bench_autonomy_fits_and_evaluates_per_history_length():
    args = ["bench", "autonomy", "--task", "gripper_drawer", "--operator", "expert", "--episodes", "2"]
    result = CliRunner().invoke(
        main,
        [*args, "--obs-horizons", "1,2", "--eval-episodes", "1", "--train-steps", "20", "--hidden", "32",
         "--consensus", "1,3", "--action-smoothing", "0,5", "--idle-window", "0", "--holdout-episodes", "0",
         "--json"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    rows = [json.loads(line) for line in result.output.splitlines() if line.startswith("{")]
    assert [r["obs_horizon"] for r in rows] == [1] * 4 + [2] * 4 and {r["hidden"] for r in rows} == {32}
    assert [r["action_smoothing"] for r in rows] == [0, 0, 5, 5] * 2
    assert [r["consensus"] for r in rows] == [1, 3] * 4 and all(len(r["outcomes_heldout"]) == 1 for r in rows)
    for r in rows:
        assert r["valid_episodes"] == 2 and r["train_steps"] == 20 and r["frames"] > 0  # the scripted expert succeeds
        # the held-out rate is the mean of its outcomes (one here), beside that count's Wilson interval
        assert r["autonomy_heldout"] == float(np.mean(r["outcomes_heldout"]))
        assert r["wilson95_heldout"] == pytest.approx(wilson_interval(sum(r["outcomes_heldout"]), 1), abs=1e-4)
        assert r["autonomy_train_seeds"] in (0.0, 0.5, 1.0)  # k of the 2 training seeds
        assert r["action_error_holdout"] is None and r["idle_frames_dropped"] == 0.0
        out = r["failures"]["outcomes"]
        assert sum(out.values()) == 1 and out["success"] == int(r["outcomes_heldout"][0])
    bad = CliRunner().invoke(main, ["bench", "autonomy", "--obs-horizons", "0,x"])
    assert bad.exit_code != 0 and "comma-separated integers >= 1" in bad.output
    bad = CliRunner().invoke(main, ["bench", "autonomy", "--hidden", "-3"])
    assert bad.exit_code != 0 and "InvalidFieldError" in bad.output and "width >= 1" in bad.output
    for text in ("0", "1,x", "1,,8", ""):
        bad = CliRunner().invoke(main, ["bench", "autonomy", "--consensus", text])
        assert bad.exit_code != 0 and "--consensus" in bad.output and "integers >= 1" in bad.output
    for noise in ("0,x", "0,1.5", "0,,0.1", ""):
        bad = CliRunner().invoke(main, ["bench", "autonomy", "--cond-noise", noise])
        assert bad.exit_code != 0 and "--cond-noise" in bad.output and "numbers in [0, 1]" in bad.output
    for window in ("0,4", "-1", "0,x", ""):
        bad = CliRunner().invoke(main, ["bench", "autonomy", "--action-smoothing", window])
        assert bad.exit_code != 0 and "--action-smoothing" in bad.output and "odd integers" in bad.output
    for window in ("1", "0,-3", "x", ""):
        bad = CliRunner().invoke(main, ["bench", "autonomy", "--idle-window", window])
        assert bad.exit_code != 0 and "--idle-window" in bad.output and "integers >= 2" in bad.output
    bad = CliRunner().invoke(main, ["bench", "autonomy", "--sources", "scripted,telepathy"])
    assert bad.exit_code != 0 and "UnknownChoiceError" in bad.output and "human-perfect" in bad.output


def test_bench_autonomy_diagnoses_each_demonstration_source_on_the_same_seeds():
    """Scripted vs teleoperated demonstrations: the diagnosis names what each is made of and how the agent fails."""
    args = ["bench", "autonomy", "--task", "hand_hammer", "--sources", "scripted,human-perfect", "--episodes", "2"]
    result = CliRunner().invoke(
        main,
        [*args, "--obs-horizons", "2", "--eval-episodes", "1", "--train-steps", "20", "--hidden", "32",
         "--holdout-episodes", "1", "--idle-window", "0,10", "--json"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    rows = [json.loads(line) for line in result.output.splitlines() if line.startswith("{")]
    assert [(r["operator"], r["idle_window"]) for r in rows] == [
        ("expert", 0), ("expert", 10), ("simulated_human:perfect:no_noise", 0),
        ("simulated_human:perfect:no_noise", 10),
    ]  # fmt: skip
    scripted, teleop = rows[0]["demonstrations"], rows[2]["demonstrations"]
    for d in (scripted, teleop):
        assert d["episodes"] == 2 and abs(sum(d["phase_share"].values()) - 1.0) < 0.01
    # the teleoperated hand waits at the grasp: longer episodes, a larger share of them closing and pausing
    assert teleop["mean_steps"] > 1.5 * scripted["mean_steps"]
    assert teleop["phase_share"]["close"] > 2 * scripted["phase_share"]["close"]
    assert teleop["pause_frames"] > scripted["pause_frames"] + 0.2
    assert rows[3]["idle_frames_dropped"] > 0.2 and rows[2]["idle_frames_dropped"] == 0.0
    for r in rows:
        err = r["action_error_holdout"]
        assert err["frames"] > 0 and err["all"] > 0 and err["wrist"] > 0 and err["fingers"] > 0


def test_bench_influence_on_a_collected_dataset(tmp_path):
    ds = str(tmp_path / "ds")
    collect = ["collect", "--task", "gripper_drawer", "--operator", "expert", "--episodes", "2", "--out", ds]
    assert CliRunner().invoke(main, collect).exit_code == 0
    args = ["bench", "influence", "--dataset", ds, "--gammas", "0,1", "--states", "3", "--draws", "1"]
    result = CliRunner().invoke(main, [*args, "--train-steps", "20", "--json"])
    assert result.exit_code == 0, result.output
    rows = [json.loads(line) for line in result.output.splitlines() if line.startswith("{")]
    assert [(r["gamma"], r["k"]) for r in rows] == [(0.0, 0), (1.0, 50)]
    assert rows[0]["influence"] == [1.0] * 7 and rows[1]["influence"] == [0.0] * 7
    bad = CliRunner().invoke(main, [*args[:-2], "--gammas", "half"])
    assert bad.exit_code != 0 and "comma-separated numbers" in bad.output
