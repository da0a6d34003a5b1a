"""The collection loop and Algorithm 1 on a real MuJoCo gripper task, with real datasets and agents."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dexshare.agents import load_agent
from dexshare.blend import FixedRatio, IdentityBlender
from dexshare.datasets.lerobot_format import dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter
from dexshare.errors import InvalidFieldError, NoValidEpisodesError, UnknownChoiceError
from dexshare.learn.collect import EVAL_SEED_OFFSET, collect_episodes, valid_training_data
from dexshare.learn.loop import JointLearning, JointLearningConfig
from dexshare.learn.metrics import EpisodeRecord, collection_speed, summarize
from dexshare.operators.registry import build_operator
from dexshare.sim import make

TASK = "gripper_drawer"


def _writer(task, root):
    return DatasetWriter(root, fps=20, features=dexshare_features(task.obs_size, task.action_size), robot_type="panda")


def test_collection_speed_arithmetic():
    # 3 successes in 5 attempts, 200 steps at 20 Hz = 10 s of teleoperation + 5 x 10 s resets = 60 s
    assert collection_speed(3, 200, 5, 20.0, 10.0) == pytest.approx(3 / 60 * 3600)
    assert collection_speed(0, 0, 0, 20.0, 10.0) == 0.0
    recs = [
        EpisodeRecord(
            seed=0, success=True, steps=40, gamma_mean=0.0, wall_s=0.1, operator_time_s=12.0, mode="human", round=0
        ),
        EpisodeRecord(
            seed=1,
            success=False,
            steps=100,
            gamma_mean=0.5,
            wall_s=0.1,
            operator_time_s=15.0,
            mode="shared",
            round=0,
            clipped_steps=3,
        ),
        EpisodeRecord(
            seed=2, success=True, steps=60, gamma_mean=1.0, wall_s=0.1, operator_time_s=13.0, mode="shared", round=0
        ),
    ]
    s = summarize(recs, 20.0, 10.0)
    assert (s.episodes, s.successes, s.clipped_steps) == (3, 2, 3)
    assert s.success_rate == pytest.approx(2 / 3)
    assert s.horizon == pytest.approx(50.0)  # mean of the successful attempts only
    assert s.operator_time_s == pytest.approx(200 / 20 + 30)
    assert s.collection_speed == pytest.approx(2 / 40 * 3600)
    assert s.gamma_mean == pytest.approx((0 * 40 + 0.5 * 100 + 1.0 * 60) / 200)  # step-weighted
    assert summarize([], 20.0).horizon is None
    with pytest.raises(InvalidFieldError):
        collection_speed(1, 10, 1, 0.0, 10.0)


def test_gamma0_collection_records_the_operator_actions_exactly(tmp_path):
    task = make(TASK)
    op = build_operator("noisy_expert", task, skill="novice", seed=3)
    with _writer(task, tmp_path / "ds") as w:
        recs = collect_episodes(
            task,
            op,
            IdentityBlender(7),
            FixedRatio(0.0),
            2,
            writer=w,
            seed=5,
            round_index=4,
            operator_name="noisy",
            progress=False,
        )
    ds = DexshareDataset(tmp_path / "ds")
    assert ds.num_episodes == 2 and [r.dataset_index for r in recs] == [0, 1]
    # the same operator replayed on a fresh task with the same seeds gives the recorded a_h, and a_s == a_h
    task2 = make(TASK)
    op2 = build_operator("noisy_expert", task2, skill="novice", seed=3)
    for i, rec in enumerate(recs):
        e = ds.episodes[i]
        assert (e.mode, e.operator, e.round, e.success, e.length) == ("human", "noisy", 4, rec.success, rec.steps)
        assert e.extra["seed"] == 5 + i
        data = ds.episode(i)
        np.testing.assert_array_equal(data["action"], data["action.human"])
        assert np.all(data["gamma"] == 0.0)
        obs, info = task2.reset(seed=5 + i)
        op2.reset(5 + i)
        for t in range(rec.steps):
            np.testing.assert_allclose(data["observation.state"][t], obs, atol=1e-6)
            a = op2.act(obs, info).action
            assert np.array_equal(data["action.human"][t], a.astype(np.float32))
            obs, _, _, _, info = task2.step(a)
        assert bool(info["success"]) == rec.success


def test_joint_learning_two_rounds(tmp_path):
    import torch

    from dexshare.agents import load_agent

    cfg = JointLearningConfig(
        task=TASK,
        operator="noisy_expert",
        skill="expert",
        rounds=2,
        episodes=3,
        gamma=0.5,
        train_steps=60,
        finetune_steps=30,
        eval_gammas=(0.0, 1.0),
        eval_episodes=2,
    )
    snapshots = []
    jl = JointLearning(
        cfg,
        tmp_path / "run",
        progress=False,
        log=lambda line: (
            snapshots.append({k: v.clone() for k, v in jl.agent._net.state_dict().items()})
            if "fit on" in line or "finetune on" in line
            else None
        ),
    )
    res = jl.run()
    # per-round metrics
    assert [r.round for r in res.rounds] == [0, 1]
    r0, r1 = res.rounds
    assert r0.gamma == 0.0 and not r0.assisted and r1.gamma == 0.5 and r1.assisted
    assert r0.train["kind"] == "fit" and r0.train["steps"] == 60
    assert r1.train["kind"] == "finetune" and r1.train["steps"] == 30
    for r in res.rounds:
        assert r.collection.episodes == 3 and set(r.eval) == {0.0, 1.0} and r.eval[0.0].episodes == 2
    assert r0.collection.gamma_mean == 0.0 and r1.collection.gamma_mean == pytest.approx(0.5)
    # the dataset: 6 episodes with the right per-episode metadata
    ds = DexshareDataset(res.dataset)
    assert ds.num_episodes == 6
    assert [e.round for e in ds.episodes] == [0, 0, 0, 1, 1, 1]
    assert [e.mode for e in ds.episodes] == ["human"] * 3 + ["shared"] * 3
    assert {e.operator for e in ds.episodes} == {"noisy_expert:expert"}
    assert sum(bool(e.success) for e in ds.episodes[:3]) == r0.collection.successes
    assert sum(bool(e.success) for e in ds.episodes[3:]) == r1.collection.successes
    assert r1.valid_episodes == len(ds.select(success=True))
    shared = ds.episode(3)
    assert not np.array_equal(shared["action"], shared["action.human"]) and np.all(shared["gamma"] == 0.5)
    # the agent was trained, then fine-tuned (its weights changed), and the checkpoint loads to the same outputs
    assert len(snapshots) == 2
    assert any(not torch.equal(snapshots[0][k], snapshots[1][k]) for k in snapshots[0])
    agent = load_agent(res.checkpoint)
    assert agent.steps_trained == 90 and agent.rounds == 1
    states = ds.episode(0)["observation.state"][:4]
    assert agent.config.obs_horizon == 2  # the loop's agent sees the state history (AGENT_OBS_HORIZON)
    s = np.stack([states[t : t + 2] for t in range(3)])  # (B, T, S) explicit histories
    np.testing.assert_allclose(agent.act(s, 0, deterministic=True), jl.agent.act(s, 0, deterministic=True), atol=1e-6)
    # JSON-ready results
    d = res.to_dict()
    assert d["rounds"][1]["eval"]["1"]["episodes"] == 2 and d["config"]["eval_gammas"] == [0.0, 1.0]


def test_evaluation_uses_held_out_seeds():
    task = make(TASK)
    op = build_operator("expert", task)
    recs = collect_episodes(task, op, IdentityBlender(), FixedRatio(0.0), 1, seeds=[EVAL_SEED_OFFSET], progress=False)
    assert recs[0].seed == EVAL_SEED_OFFSET and recs[0].success  # the scripted expert alone succeeds


def test_bad_input_is_named():
    with pytest.raises(UnknownChoiceError, match="auto"):
        JointLearningConfig(gamma="sometimes")
    with pytest.raises(InvalidFieldError):
        JointLearningConfig(gamma=0.0)  # assisted rounds need gamma > 0
    with pytest.raises(UnknownChoiceError, match="noisy_expert"):
        JointLearningConfig(operator="nobody")
    with pytest.raises(InvalidFieldError):
        JointLearningConfig(eval_gammas=(0.0, 1.5), eval_episodes=2)
    task = make(TASK)
    with pytest.raises(UnknownChoiceError, match="novice"):
        build_operator("noisy_expert", task, skill="wizard")
    with pytest.raises(InvalidFieldError):
        collect_episodes(task, build_operator("expert", task), IdentityBlender(22), FixedRatio(0.0), 1, progress=False)


def test_no_valid_episode_is_a_named_error(tmp_path):
    task = make(TASK, horizon=3)  # too short to open the drawer
    with _writer(task, tmp_path / "ds") as w:
        collect_episodes(
            task, build_operator("expert", task), IdentityBlender(), FixedRatio(0.0), 2, writer=w, progress=False
        )
    with pytest.raises(NoValidEpisodesError, match="success = true"):
        valid_training_data(DexshareDataset(tmp_path / "ds"))


def test_joint_learning_blends_by_measured_share(tmp_path):
    cfg = JointLearningConfig(
        task=TASK,
        operator="noisy_expert",
        skill="expert",
        rounds=2,
        episodes=2,
        gamma=0.5,
        train_steps=60,
        finetune_steps=20,
        gamma_map="share",
    )
    res = JointLearning(cfg, tmp_path / "run", progress=False).run()
    table = np.asarray(res.rounds[0].train["share_table"])
    assert table.shape == (51,) and table[0] == 1.0 and table[-1] == 0.0
    k = int(np.argmin(np.abs(table - 0.5)))
    # round 1 collected at the k that leaves the human the share nearest 0.5; gamma is the agent's measured share
    assert res.rounds[1].collection.gamma_mean == pytest.approx(1.0 - table[k], abs=1e-4)
    assert len(res.rounds[1].train["share_table"]) == 51  # measured again after the fine-tune
    with pytest.raises(UnknownChoiceError, match="share"):
        JointLearningConfig(gamma_map="nominal")
    assert load_agent(res.checkpoint).config.hidden == 256  # agent_hidden=0: the agent's default width


def test_agent_width_reaches_the_loop_agent(tmp_path):
    from dexshare.experiments.study import StudyConfig

    with pytest.raises(InvalidFieldError, match="agent_hidden"):
        JointLearningConfig(agent_hidden=-1)
    assert StudyConfig(agent_hidden=48).loop_config("expert").agent_hidden == 48
    cfg = JointLearningConfig(task=TASK, operator="expert", rounds=1, episodes=1, train_steps=5, agent_hidden=48)
    res = JointLearning(cfg, tmp_path / "run", progress=False).run()
    agent = load_agent(res.checkpoint)
    assert agent.config.hidden == 48 and agent.config.obs_horizon == 2


def _gamma_problems(res) -> list[str]:
    """The rounds whose reported mean γ is not the mean of the γ recorded in their episodes' frames."""
    ds = DexshareDataset(res.dataset)
    frames: dict[int, list[float]] = {}
    for i, episode in enumerate(ds.episodes):
        frames.setdefault(episode.round, []).extend(np.ravel(ds.episode(i, ["gamma"])["gamma"]).tolist())
    return [
        f"round {r.round}"
        for r in res.rounds
        if r.collection.gamma_mean != pytest.approx(float(np.mean(frames[r.round])), abs=1e-6)
    ]


def test_joint_learning_with_the_confidence_blender(tmp_path):
    from dexshare.blend import ConfidenceBlender

    cfg = JointLearningConfig(
        task=TASK,
        operator="noisy_expert",
        skill="expert",
        rounds=2,
        episodes=2,
        gamma="confidence",
        train_steps=60,
        finetune_steps=20,
        eval_gammas=(0.0,),
        eval_episodes=1,
        consensus=3,
    )
    jl = JointLearning(cfg, tmp_path / "run", progress=False)
    res = jl.run()
    assert isinstance(jl._blender("confidence")[0], ConfidenceBlender)
    assert jl._blender("confidence")[0].consensus == 3 and jl._blender(0.5)[0].consensus == 3
    assert res.rounds[1].assisted and res.rounds[1].gamma == "confidence"
    # the reported γ is the blend's, step by step: each round's mean is the mean of its frames' γ, and round 0 is
    # the operator alone (γ = 0 exactly)
    assert _gamma_problems(res) == []
    assert res.rounds[0].collection.gamma_mean == 0.0
    # planted defect: a round reporting the γ it asked for (0.5) instead of the blend's
    planted = replace(res.rounds[1], collection=replace(res.rounds[1].collection, gamma_mean=0.5))
    assert _gamma_problems(replace(res, rounds=(res.rounds[0], planted))) == ["round 1"]
    assert set(res.rounds[1].eval) == {0.0, "confidence"}
    assert jl.agent is not None and jl.agent.action_bounds is not None  # the loop fits with the task's box


def test_refit_trains_a_fresh_agent_on_all_valid_data(tmp_path):
    with pytest.raises(UnknownChoiceError, match="finetune, refit"):
        JointLearningConfig(retrain="scratch")
    for bad in (0, 1.5, True):
        with pytest.raises(InvalidFieldError, match="consensus"):
            JointLearningConfig(consensus=bad)
    from dexshare.experiments.study import StudyConfig

    assert StudyConfig(retrain="refit").loop_config("expert").retrain == "refit"
    cfg = JointLearningConfig(
        task=TASK,
        operator="noisy_expert",
        skill="expert",
        rounds=2,
        episodes=3,
        gamma=0.02,  # k = 1: round 1 succeeds as often as round 0 whatever 40 fit steps left the agent
        train_steps=40,
        finetune_steps=10,
        retrain="refit",
    )
    agents = []
    jl = JointLearning(cfg, tmp_path / "run", progress=False, log=lambda line: agents.append(jl.agent))
    res = jl.run()
    r0, r1 = res.rounds
    assert r0.train["kind"] == "fit" and r1.train["kind"] == "fit" and r1.train["steps"] == 40
    agent = load_agent(res.checkpoint)
    assert agent.steps_trained == 40 and agent.rounds == 0  # a fresh fit, not 40 + 10 fine-tune steps
    assert len({id(a) for a in agents if a is not None}) == 2  # a new agent object after round 1
    # its action normaliser spans every valid episode so far, not round 0's alone (what finetune keeps)
    ds = DexshareDataset(res.dataset)
    _, a_all, _, valid = valid_training_data(ds)
    _, a_first, _, _ = valid_training_data(ds, [i for i in valid if ds.episodes[i].round == 0])
    np.testing.assert_allclose(agent.action_norm.lo, a_all.min(0))
    np.testing.assert_allclose(agent.action_norm.hi, a_all.max(0))
    assert len(a_all) > len(a_first) and not np.allclose(agent.action_norm.lo, a_first.min(0))


def test_action_smoothing_reaches_the_loop_agent_and_the_dataset_keeps_the_executed_actions(tmp_path):
    for bad in (2, -1, True):
        with pytest.raises(InvalidFieldError, match="action_smoothing"):
            JointLearningConfig(action_smoothing=bad)
    from dexshare.agents._arrays import smooth_episodes
    from dexshare.experiments.study import StudyConfig

    assert StudyConfig(action_smoothing=5).loop_config("expert").action_smoothing == 5
    cfg = JointLearningConfig(
        task=TASK, operator="noisy_expert", skill="expert", rounds=1, episodes=3, train_steps=20, action_smoothing=5
    )
    res = JointLearning(cfg, tmp_path / "run", progress=False).run()
    agent = load_agent(res.checkpoint)
    assert agent.config.action_smoothing == 5  # saved with the checkpoint: a later finetune smooths alike
    _, a, ends, _ = valid_training_data(DexshareDataset(res.dataset))
    smoothed = smooth_episodes(a, ends, 5)
    assert not np.allclose(smoothed, a)  # the recorded actions are the executed ones, not smoothed
    np.testing.assert_allclose(agent.action_norm.lo, smoothed.min(0), rtol=1e-5)
    np.testing.assert_allclose(agent.action_norm.hi, smoothed.max(0), rtol=1e-5)


def _prior(root, n=2, task_name=TASK):
    from dexshare.learn.collect import collect_demonstrations

    task = make(task_name)
    op = build_operator("noisy_expert", task, skill="expert", seed=5)
    return collect_demonstrations(task, op, n, root, seed=3_000_000, progress=False)


def test_prior_demonstrations_join_every_training_and_stay_apart(tmp_path):
    records = _prior(tmp_path / "prior")
    prior_ds = DexshareDataset(tmp_path / "prior")
    assert sum(r.success for r in records) == 2 and prior_ds.num_episodes == len(records)
    ps, pa, _, _ = valid_training_data(prior_ds)
    cfg = JointLearningConfig(
        task=TASK, operator="noisy_expert", skill="expert", rounds=1, episodes=2, train_steps=20,
        prior=str(tmp_path / "prior"),
    )  # fmt: skip
    res = JointLearning(cfg, tmp_path / "run", progress=False).run()
    (r0,) = res.rounds
    own = DexshareDataset(res.dataset)
    assert own.num_episodes == 2 and DexshareDataset(tmp_path / "prior").num_episodes == len(records)
    s, a, _, valid = valid_training_data(own)
    assert r0.train["prior_episodes"] == 2 and r0.valid_episodes == len(valid)
    assert r0.train["episodes"] == 2 + len(valid) and r0.train["samples"] == len(ps) + len(s)
    agent = load_agent(res.checkpoint)
    both = np.concatenate([pa, a])
    np.testing.assert_allclose(agent.action_norm.lo, both.min(0), rtol=1e-5)
    np.testing.assert_allclose(agent.action_norm.hi, both.max(0), rtol=1e-5)
    # no successful episode of its own (a 2-step limit): the loop trains on the prior alone
    short = JointLearningConfig(**{**cfg.to_dict(), "horizon": 2, "eval_gammas": ()})
    r0 = JointLearning(short, tmp_path / "short", progress=False).run().rounds[0]
    assert r0.valid_episodes == 0 and r0.train["episodes"] == 2 and r0.train["samples"] == len(ps)


def test_a_prior_that_does_not_fit_is_refused_before_any_work(tmp_path):
    from dexshare.errors import DatasetNotFoundError, PriorDatasetError

    with pytest.raises(InvalidFieldError, match="prior"):
        JointLearningConfig(prior="")
    base = {"task": TASK, "operator": "noisy_expert", "skill": "expert", "rounds": 1, "episodes": 1}
    with pytest.raises(DatasetNotFoundError):
        JointLearning(JointLearningConfig(**base, prior=str(tmp_path / "nothing")), tmp_path / "a")
    _prior(tmp_path / "pushes", n=1, task_name="gripper_push_cube")
    with pytest.raises(PriorDatasetError, match=r"observation.state has shape \(20,\).*of shape \(16,\)"):
        JointLearning(JointLearningConfig(**base, prior=str(tmp_path / "pushes")), tmp_path / "b")
    with pytest.raises(PriorDatasetError, match="own dataset"):
        JointLearning(JointLearningConfig(**base, prior=str(tmp_path / "c" / "dataset")), tmp_path / "c")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
