"""``dexshare bench assist`` and :mod:`dexshare.experiments.assist`: arms, configs, the JSON of a small run."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.errors import InvalidFieldError, UnknownChoiceError
from dexshare.experiments.assist import AssistConfig, parse_arms, run_assist
from dexshare.stats import wilson_interval


def test_parse_arms_normalises_and_validates():
    assert parse_arms("0, 0.10,auto,confidence,confidence:0.5,share:0.5,1") == (
        "0",
        "0.1",
        "auto",
        "confidence",
        "confidence:0.5",
        "share:0.5",
        "1",
    )
    assert parse_arms("confidence:1") == ("confidence",)
    assert parse_arms("confidence/0.10,confidence:0.5/0") == ("confidence/0.1", "confidence:0.5/0")
    for bad, error in (
        ("", InvalidFieldError),
        ("1.5", InvalidFieldError),
        ("0,0.0", InvalidFieldError),
        ("share:1", InvalidFieldError),
        ("confidence:0", InvalidFieldError),
        ("confidence/1", InvalidFieldError),
        ("confidence/-0.1", InvalidFieldError),
        ("fast", UnknownChoiceError),
        ("nan", InvalidFieldError),
    ):
        with pytest.raises(error):
            parse_arms(bad)


def test_assist_config_refuses_bad_input():
    with pytest.raises(UnknownChoiceError, match="noisy_pilot"):
        AssistConfig(operator="joystick")
    with pytest.raises(InvalidFieldError):
        AssistConfig(episodes=0)
    with pytest.raises(InvalidFieldError):
        AssistConfig(epsilon=1.5)
    with pytest.raises(UnknownChoiceError):
        AssistConfig(demo_source="video")
    with pytest.raises(UnknownChoiceError, match="heldout"):
        AssistConfig(seed_set="test")
    for bad in (-0.1, 2.5, float("nan"), True):
        with pytest.raises(InvalidFieldError, match="reaction_time_s"):
            AssistConfig(reaction_time_s=bad)
    with pytest.raises(InvalidFieldError, match="simulated_human"):
        AssistConfig(operator="noisy_pilot", reaction_time_s=0.1)
    assert AssistConfig(operator="simulated_human").demo_source == "simulated_human"


def test_reaction_time_override_reaches_the_operator():
    from dexshare.experiments.assist import make_operator
    from dexshare.sim import make

    task = make("gripper_drawer")
    op, label = make_operator(AssistConfig(task="gripper_drawer", skill="expert", reaction_time_s=0.0), task)
    assert op.skill.reaction_time_s == 0.0 and op.reaction_steps == 0
    assert label == "simulated_human:expert:reaction_0s"
    op, label = make_operator(AssistConfig(task="gripper_drawer", skill="expert"), task)
    assert op.skill.reaction_time_s == 0.15 and label == "simulated_human:expert"
    assert AssistConfig(operator="noisy_pilot").demo_source == "scripted"


def test_cli_names_a_bad_arm_before_any_work():
    res = CliRunner().invoke(main, ["bench", "assist", "--arms", "0,fast", "--json"])
    assert res.exit_code == 1 and "UnknownChoiceError" in res.output


def test_a_small_run_reports_every_arm_on_the_same_seeds():
    from dexshare.learn.quick_agent import train_quick_agent
    from dexshare.sim import make

    task = make("gripper_drawer")
    agent = train_quick_agent(task, episodes=2, steps=30).agent
    cfg = AssistConfig(task="gripper_drawer", operator="noisy_pilot", arms=("0", "confidence", "1"), episodes=2)
    out = run_assist(cfg, agent=agent)
    json.dumps(out)
    assert [r["arm"] for r in out["arms"]] == ["0", "confidence", "1"]
    assert out["seeds"] == [1_000_000, 1_000_001] and out["operator"] == "noisy_pilot:0.6"
    assert out["seed_set"] == "heldout"
    for r in out["arms"]:  # k of the 2 seeds, beside k's Wilson interval
        assert r["success"] == pytest.approx(r["wins"] / 2, abs=1e-4)
        assert r["wilson95"] == pytest.approx(list(wilson_interval(r["wins"], 2)), abs=1e-4)
    assert "vs_operator_alone" in out["arms"][1] and "vs_agent_alone" in out["arms"][1]
    assert out["arms"][0]["gamma_mean"] == 0.0 and out["arms"][2]["gamma_mean"] == 1.0
    for r in out["arms"]:
        assert 0 <= r["timeouts"] <= 2 - r["wins"] and 0 < r["steps_mean"] <= task.horizon


def test_calibration_seed_set_runs_on_the_calibration_seeds():
    from dexshare.learn.quick_agent import train_quick_agent
    from dexshare.operators.calibration import CALIBRATION_SEED_OFFSET
    from dexshare.sim import make

    agent = train_quick_agent(make("gripper_drawer"), episodes=1, steps=5).agent
    cfg = AssistConfig(task="gripper_drawer", operator="noisy_pilot", arms=("0",), episodes=2, seed_set="calibration")
    out = run_assist(cfg, agent=agent)
    assert out["seeds"] == [CALIBRATION_SEED_OFFSET, CALIBRATION_SEED_OFFSET + 1]
    assert out["seed_set"] == "calibration"


def test_consensus_arms_build_their_blender_with_n_samples():
    from dexshare.blend import ConfidenceBlender, DiffusionBlender, IdentityBlender
    from dexshare.experiments.assist import arm_blender
    from dexshare.learn.quick_agent import train_quick_agent
    from dexshare.sim import make

    assert parse_arms("0.50*8,confidence*8,1*8,auto*4,share:0.5*2,0.5*1,1") == (
        "0.5*8",
        "confidence*8",
        "1*8",
        "auto*4",
        "share:0.5*2",
        "0.5",
        "1",
    )
    for bad in ("0*8", "0.5*0", "0.5*x", "0.5**8", "0.5*-1", "0.5*8,0.50*8", "fast*8"):
        with pytest.raises((InvalidFieldError, UnknownChoiceError)):
            parse_arms(bad)
    task = make("gripper_drawer")
    agent = train_quick_agent(task, episodes=1, steps=10).agent
    for arm, kind, n, gamma in (
        ("0.5*8", DiffusionBlender, 8, 0.5),
        ("1*3", DiffusionBlender, 3, 1.0),
        ("confidence*8", ConfidenceBlender, 8, 1.0),
        ("0.5", DiffusionBlender, 1, 0.5),
    ):
        blender, ratio = arm_blender(arm, agent, task.action_size)
        assert type(blender) is kind and blender.consensus == n and ratio.gamma == gamma
    assert isinstance(arm_blender("0", agent, task.action_size)[0], IdentityBlender)
