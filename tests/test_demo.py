"""``dexshare demo`` / ``collect`` / ``train`` / ``study`` / ``downstream`` end to end at tiny sizes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from dexshare.cli import main
from dexshare.learn.collect import DEFAULT_ASSIST
from dexshare.stats import wilson_interval

FIGURES = {"success_rate", "wilson95", "horizon", "collection_speed"}


def _rate_problems(stats: dict, n: int) -> list[str]:
    """What is wrong with a success rate over ``n`` attempts: not ``k / n``, or not beside k's Wilson interval."""
    rate, problems = stats["success_rate"], []
    k = round(rate * n)
    if abs(rate - k / n) > 1e-9:
        problems.append(f"{rate} is not k / {n}")
    if stats["wilson95"] != pytest.approx([round(v, 4) for v in wilson_interval(k, n)], abs=1e-4):
        problems.append(f"interval {stats['wilson95']} is not the Wilson 95 % interval of {k} / {n}")
    return problems


def _json(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_demo_quick_json(tmp_path):
    from dexshare.agents import load_agent
    from dexshare.datasets.reader import DexshareDataset

    out = tmp_path / "demo"
    args = ["demo", "--quick", "--json", "--quiet", "--operator", "noisy_expert", "--task", "gripper_drawer"]
    data = _json(CliRunner().invoke(main, [*args, "--out", str(out)]))
    assert set(data["assisted"]) == FIGURES and set(data["unassisted"]) == FIGURES
    n = data["eval_episodes"]
    for arm in ("assisted", "unassisted", "autonomy"):  # k of the n held-out attempts, with k's Wilson interval
        assert _rate_problems(data[arm], n) == [], arm
    assert _rate_problems({"success_rate": 0.55, "wilson95": [0.0, 1.0]}, 2) == [  # planted: no k of 2 gives it
        "0.55 is not k / 2",
        "interval [0.0, 1.0] is not the Wilson 95 % interval of 1 / 2",
    ]
    assert data["gamma"] == DEFAULT_ASSIST  # the demo runs the loop's shipped default
    assert [r["round"] for r in data["rounds"]] == [0, 1] and data["rounds"][0]["gamma"] == 0.0
    assert set(data["success_vs_gamma"]) == {"0.0", "0.25", "0.5", "0.75", "1.0", DEFAULT_ASSIST}
    assert data["prior"] == str(out / "prior") and len(DexshareDataset(out / "prior").select(success=True)) == 2
    gain = data["assisted"]["success_rate"] - data["unassisted"]["success_rate"]
    assert data["paired"]["vs_unassisted"]["diff"] == round(gain, 4) and "vs_agent_alone" in data["paired"]
    # the run folder: dataset, checkpoint, self-contained report
    ds = DexshareDataset(out / "dataset")
    assert ds.num_episodes == 6 and {e.mode for e in ds.episodes} == {"human", "shared"}
    if data["checkpoint"]:
        agent = load_agent(data["checkpoint"])
        assert agent.act(np.zeros(ds.features["observation.state"].shape), 0).shape == (7,)
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 2 and "<script src" not in page and "unassisted" in page
    assert json.loads((out / "result.json").read_text())["assisted"] == data["assisted"]


def test_demo_with_prior_demonstrations(tmp_path):
    from dexshare.datasets.reader import DexshareDataset

    out = tmp_path / "demo"
    args = ["demo", "--quick", "--json", "--quiet", "--operator", "noisy_expert", "--prior-episodes", "2",
            "--prior-skill", "expert", "--out", str(out)]  # fmt: skip
    data = _json(CliRunner().invoke(main, args))
    assert data["prior"] == str(out / "prior") and len(DexshareDataset(out / "prior").select(success=True)) == 2
    assert DexshareDataset(out / "dataset").num_episodes == 6  # the loop's own episodes only
    bad = CliRunner().invoke(main, [*args[:-2], "--prior", str(out / "prior"), "--out", str(tmp_path / "b")])
    assert bad.exit_code != 0 and "InvalidFieldError" in bad.output and not (tmp_path / "b").exists()
    given = CliRunner().invoke(main, [*args[:6], "--prior", str(out / "prior"), "--out", str(tmp_path / "g")])
    assert _json(given)["prior"] == str(out / "prior") and not (tmp_path / "g" / "prior").exists()
    bad = CliRunner().invoke(main, [*args[:-4], "--prior-skill", "wizard", "--out", str(tmp_path / "c")])
    assert bad.exit_code != 0 and "wizard" in bad.output and not (tmp_path / "c").exists()


def test_demo_retarget_only_keeps_the_retargeting_demo():
    data = _json(CliRunner().invoke(main, ["demo", "--retarget-only", "--json", "--frames", "5"]))
    assert {r["robot"] for r in data["retargeting"]} >= {"allegro_right", "panda_gripper"}
    assert all(r["joint_limit_violations"] == 0 for r in data["retargeting"])


def test_collect_then_train_then_collect_with_the_agent(tmp_path):
    from dexshare.datasets.reader import DexshareDataset

    ds_dir, ckpt = str(tmp_path / "ds"), str(tmp_path / "agent")
    base = ["--task", "gripper_drawer", "--operator", "noisy_expert", "--skill", "expert", "--out", ds_dir, "--json"]
    r = _json(CliRunner().invoke(main, ["collect", *base, "--episodes", "2"]))
    assert r["episodes"] == 2 and r["gamma"] == 0.0
    t = _json(CliRunner().invoke(main, ["train", "--dataset", ds_dir, "--out", ckpt, "--steps", "20", "--json"]))
    assert t["mode"] == "fit" and t["kind"] == "diffusion" and t["steps"] == 20 and t["valid_episodes"] >= 1
    args = ["collect", *base, "--episodes", "1", "--gamma", "0.5", "--agent", ckpt, "--round", "1", "--seed", "9"]
    r = _json(CliRunner().invoke(main, args))
    assert r["episodes"] == 1 and r["gamma_mean"] == 0.5
    ds = DexshareDataset(ds_dir)
    assert [e.mode for e in ds.episodes] == ["human", "human", "shared"] and ds.episodes[2].round == 1
    ft = ["train", "--dataset", ds_dir, "--out", ckpt, "--finetune", ckpt, "--steps", "5", "--json"]
    assert _json(CliRunner().invoke(main, ft))["mode"] == "finetune"
    # gamma > 0 without an agent is a named error listing what is valid
    bad = CliRunner().invoke(main, ["collect", *base, "--episodes", "1", "--gamma", "0.5"])
    assert bad.exit_code != 0 and "InvalidFieldError" in bad.output and "--agent" in bad.output
    bad = CliRunner().invoke(main, ["collect", *base, "--episodes", "1", "--gamma", "2"])
    assert bad.exit_code != 0 and "InvalidGammaError" in bad.output


def test_study_tiny(tmp_path):
    args = [
        "study",
        "--task",
        "gripper_drawer",
        "--operator",
        "noisy_expert",
        "--skills",
        "novice,expert",
        "--rounds",
        "2",
        "--episodes",
        "2",
        "--eval-episodes",
        "2",
        "--train-steps",
        "30",
        "--finetune-steps",
        "10",
        "--quiet",
        "--json",
        "--out",
        str(tmp_path / "study"),
    ]
    data = _json(CliRunner().invoke(main, args))
    assert [s["skill"] for s in data["skills"]] == ["novice", "expert"]
    for s in data["skills"]:
        assert len(s["success_per_round"]) == 2 and len(s["success_vs_gamma"]) == 2
        assert set(s["success_vs_gamma"][0]) == {"0.0", "0.25", "0.5", "0.75", "1.0", DEFAULT_ASSIST}
        assert s["success_gain"] == s["assisted"]["success_rate"] - s["unassisted"]["success_rate"]
        assert set(s["goals"]) == {
            "success_gain",
            "early_gain",
            "no_harm",
            "horizon_ratio",
            "speed_ratio",
            "success_non_decreasing",
            "autonomy",
        }
        # paired over the same held-out seeds: the paired difference is the difference of the rates
        assert s["paired"]["vs_unassisted"]["diff"] == round(s["success_gain"], 4)
        auto = s["autonomy"]
        assert s["paired"]["vs_agent_alone"]["diff"] == round(s["assisted"]["success_rate"] - auto["success_rate"], 4)
        assert len(s["assisted"]["outcomes"]) == 2 and len(s["assisted"]["wilson95"]) == 2
        early = s["early"]  # round 0 was evaluated: the early regime is reported beside the better partner
        better = max(early["unassisted"], early["agent_alone"])
        assert early["vs_better_partner"]["diff"] == round(early["assisted"] - better, 4)
        assert s["goals"]["early_gain"] == (early["vs_better_partner"]["diff"] >= 0.10)
    assert (tmp_path / "study" / "report.html").read_text().count("data:image/png;base64,") == 4


def test_study_eval_gammas_are_checked_before_any_work(tmp_path):
    base = ["study", "--task", "gripper_drawer", "--out", str(tmp_path / "s"), "--quiet"]
    bad = CliRunner().invoke(main, [*base, "--eval-gammas", "0,x,1"])
    assert bad.exit_code != 0 and "InvalidGammaError" in bad.output and "0,0.5,1" in bad.output
    bad = CliRunner().invoke(main, [*base, "--eval-gammas", "0.5,1"])
    assert bad.exit_code != 0 and "InvalidFieldError" in bad.output and "includes 0" in bad.output
    bad = CliRunner().invoke(main, [*base, "--eval-gammas", "0,auto,1"])
    assert bad.exit_code != 0 and "InvalidGammaError" in bad.output
    assert not (tmp_path / "s").exists()


def test_downstream_tiny(tmp_path):
    from dexshare.datasets.reader import DexshareDataset

    args = [
        "downstream",
        "--task",
        "gripper_drawer",
        "--operator",
        "noisy_expert",
        "--skill",
        "expert",
        "--human-episodes",
        "2",
        "--mixed-human",
        "1",
        "--mixed-shared",
        "1",
        "--eval-episodes",
        "2",
        "--train-steps",
        "60",
        "--gamma",
        "0.25",
        "--horizon",
        "60",
        "--quiet",
        "--json",
        "--out",
        str(tmp_path / "ds"),
    ]
    data = _json(CliRunner().invoke(main, args))
    assert set(data["policies"]) == {"bc", "bc_rnn", "diffusion"}
    for kind, by_ds in data["policies"].items():
        assert set(by_ds) == {"40H", "10H+30S"} and by_ds["40H"]["episodes"] == 2
        assert data["gap"][kind] == by_ds["10H+30S"]["success_rate"] - by_ds["40H"]["success_rate"]
        assert data["paired"][kind]["diff"] == round(data["gap"][kind], 4)  # the same held-out seeds
    mixed = DexshareDataset(tmp_path / "ds" / "10H+30S")
    valid = [mixed.episodes[i] for i in mixed.select(success=True)]
    assert [e.mode for e in valid][:1] == ["human"] and data["datasets"]["10H+30S"]["valid"] == len(valid)
    if len(valid) < 2:  # the barely trained assistant may fail every attempt: then the result says so
        assert any("30S shared" in n for n in data["notes"])
    else:
        assert [e.mode for e in valid] == ["human", "shared"]
    assert DexshareDataset(tmp_path / "ds" / "40H").select(success=True).__len__() == 2


def test_bench_loop_json():
    args = [
        "bench",
        "loop",
        "--operator",
        "noisy_expert",
        "--skill",
        "expert",
        "--episodes",
        "2",
        "--train-steps",
        "20",
        "--json",
    ]
    data = _json(CliRunner().invoke(main, args))
    assert [r["setting"] for r in data["results"]] == ["human", "shared"]
    for r in data["results"]:
        assert r["steps"] > 0 and r["steps_per_s"] > 0 and r["ms_per_step_sim"] > 0


def test_study_collects_prior_demonstrations_first(tmp_path):
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.learn.collect import PRIOR_SEED_OFFSET

    args = ["study", "--task", "gripper_drawer", "--operator", "noisy_expert", "--skills", "novice", "--rounds", "1",
            "--episodes", "2", "--eval-episodes", "1", "--eval-gammas", "0,1", "--train-steps", "20",
            "--prior-episodes", "2", "--prior-skill", "expert", "--quiet", "--json",
            "--out", str(tmp_path / "s")]  # fmt: skip
    data = _json(CliRunner().invoke(main, args))
    prior = DexshareDataset(tmp_path / "s" / "prior")
    assert len(prior.select(success=True)) == 2
    assert all(int(e.extra["seed"]) >= PRIOR_SEED_OFFSET for e in prior.episodes)
    assert all(e.operator == "noisy_expert:expert" for e in prior.episodes)
    (skill,) = data["skills"]
    assert skill["rounds"][0]["train"]["prior_episodes"] == 2
    assert data["config"]["prior_episodes"] == 2 and data["config"]["prior_skill"] == "expert"
    base = ["study", "--task", "gripper_drawer", "--out", str(tmp_path / "bad"), "--quiet", "--prior-episodes", "2"]
    bad = CliRunner().invoke(main, [*base, "--prior", str(tmp_path / "s" / "prior")])
    assert bad.exit_code != 0 and "InvalidFieldError" in bad.output and "prior_episodes" in bad.output
    bad = CliRunner().invoke(main, [*base, "--prior-skill", "wizard"])
    assert bad.exit_code != 0 and "wizard" in bad.output and "typical" in bad.output
    bad = CliRunner().invoke(main, [*base[:-2], "--prior", str(tmp_path / "missing")])
    assert bad.exit_code != 0 and "DatasetNotFoundError" in bad.output
    assert not (tmp_path / "bad").exists()
