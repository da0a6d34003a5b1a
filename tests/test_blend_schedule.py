"""The outcome schedule: the ladder, the choice, its file, and the loop feeding it its own attempts."""

import json

import pytest

from dexshare.blend import OutcomeSchedule
from dexshare.blend.schedule import SCHEDULE_ARMS
from dexshare.errors import ArbitrationModelError, InvalidFieldError, InvalidGammaError, StaleArbitrationError


def _play(sched: OutcomeSchedule, outcome_at) -> list[float]:
    """Run attempts through the ControlRatio protocol; ``outcome_at(γ, i)`` says whether attempt i succeeds."""
    played = []
    for i in range(12):
        sched.reset()
        g = sched.gamma
        played.append(g)
        sched.end_episode(outcome_at(g, i))
    return played


def _human_alone(sched: OutcomeSchedule, successes: int, attempts: int = 10) -> None:
    for i in range(attempts):
        sched.observe(0.0, i < successes)


def test_the_ladder_climbs_while_assistance_does_not_hurt_and_chooses_the_best_share():
    sched = OutcomeSchedule()
    _human_alone(sched, 6)  # the typical operator alone: 6 of 10
    played = _play(sched, lambda g, i: True)  # a competent agent: every assisted attempt succeeds
    # each new share is tried min_trials times before the next one opens; then the best is played
    assert played[:9] == [0.25] * 3 + [0.5] * 3 + [0.75] * 3
    assert set(played[9:]) == {0.25}  # ties in posterior mean (all 1.0 rates, most attempts) go to 0.25
    assert sched.open_arms == len(SCHEDULE_ARMS)
    assert sched.chosen > 0.0


def test_a_share_that_hurts_stops_the_ladder_and_is_never_chosen():
    sched = OutcomeSchedule()
    _human_alone(sched, 10)  # an expert alone: 10 of 10
    # a weak agent: at 0.25 the expert loses 2 of 3, at any larger share it always fails
    played = _play(sched, lambda g, i: g == 0.0 or (g == 0.25 and i % 3 == 0))
    assert played[:3] == [0.25] * 3
    assert sched.open_arms == 2  # 0.5 never opened: 0.25 fell below the operator alone by more than the margin
    assert set(played[3:]) == {0.0}  # the operator alone from then on
    assert sched.chosen == 0.0


def test_a_new_agent_weighs_the_assisted_evidence_down_and_retries_a_share_that_hurt_an_early_agent():
    sched = OutcomeSchedule()
    _human_alone(sched, 6)
    for _ in range(3):  # the first agent: 0.25 cost the operator every attempt
        sched.observe(0.25, False)
    assert sched.open_arms == 2 and sched.next_index() == 0
    sched.new_agent()
    assert sched.trials.tolist() == [10.0, 1.5, 0.0, 0.0] and sched.successes[0] == 6.0  # the operator alone kept
    sched.reset()
    assert sched.gamma == 0.25  # tried again with the new agent
    for _ in range(2):
        sched.reset()
        sched.end_episode(True)
    assert sched.trials[1] == pytest.approx(3.5) and sched.rate(1) == pytest.approx(2 / 3.5)
    assert sched.open_arms == 3  # 0.57 >= 0.6 - 0.1: with the new agent 0.25 no longer hurts, 0.5 opens
    sched.reset()
    assert sched.gamma == 0.5
    # planted defect it catches: without the decay (a share closed for good by the first agent) 0.25 is never
    # tried again and the schedule stays at the operator alone
    frozen = OutcomeSchedule(decay=1.0)
    _human_alone(frozen, 6)
    for _ in range(3):
        frozen.observe(0.25, False)
    frozen.new_agent()
    frozen.reset()
    assert frozen.gamma == 0.0


def test_the_choice_reads_the_evidence_not_the_order_of_arms():
    """Planted defect it catches: choosing the largest open share (or the last one tried) picks 0.75 here."""
    sched = OutcomeSchedule(min_trials=3, margin=0.5)
    _human_alone(sched, 5)
    for g, wins in ((0.25, 3), (0.5, 2), (0.75, 1)):
        for k in range(3):
            sched.observe(g, k < wins)
    assert sched.open_arms == 4
    assert sched.chosen == 0.25
    assert sched.posterior_mean(1) == pytest.approx(4 / 5)


def test_save_load_round_trip_and_refusals(tmp_path):
    sched = OutcomeSchedule()
    _human_alone(sched, 7)
    for k in range(3):
        sched.observe(0.25, k > 0)
    path = sched.save(tmp_path / "arbitration.json", task="gripper_drawer", agent_digest="a" * 64)
    back = OutcomeSchedule.load(path, task="gripper_drawer", agent_digest="a" * 64)
    assert back.to_dict() == sched.to_dict()
    with pytest.raises(StaleArbitrationError, match="task 'hand_door'"):
        OutcomeSchedule.load(path, task="hand_door", agent_digest="a" * 64)
    with pytest.raises(StaleArbitrationError, match="agent"):
        OutcomeSchedule.load(path, task="gripper_drawer", agent_digest="b" * 64)
    with pytest.raises(ArbitrationModelError, match="no such file"):
        OutcomeSchedule.load(tmp_path / "missing.json", task="gripper_drawer", agent_digest="a" * 64)
    doc = json.loads(path.read_text())
    doc["successes"][1] = 5  # more successes than attempts
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ArbitrationModelError, match="evidence"):
        OutcomeSchedule.load(bad, task="gripper_drawer", agent_digest="a" * 64)
    bad.write_text("{not json")
    with pytest.raises(ArbitrationModelError, match="unreadable"):
        OutcomeSchedule.load(bad, task="gripper_drawer", agent_digest="a" * 64)
    assert not list(tmp_path.glob("*.tmp*"))  # no temporary file of the atomic write is left


@pytest.mark.parametrize(
    "kwargs",
    [
        {"arms": (0.25, 0.5)},
        {"arms": (0.0,)},
        {"arms": (0.0, 0.5, 0.5)},
        {"arms": (0.0, 1.5)},
        {"min_trials": 0},
        {"min_trials": True},
        {"margin": -0.1},
        {"margin": float("nan")},
        {"decay": 1.5},
    ],
)
def test_bad_settings_are_refused_by_name(kwargs):
    with pytest.raises(InvalidFieldError):
        OutcomeSchedule(**kwargs)


def test_evidence_at_a_share_that_is_not_an_arm_is_refused():
    with pytest.raises(InvalidGammaError, match="arms"):
        OutcomeSchedule().observe(0.3, True)


def test_make_assist_refuses_the_outcome_arbitration_without_a_schedule():
    from dexshare.learn.collect import make_ratio

    with pytest.raises(ArbitrationModelError, match="loop"):
        make_ratio("outcome")


def test_the_loop_feeds_its_own_attempts_to_the_schedule_and_evaluates_its_choice(tmp_path):
    """The real loop path: every attempt's outcome reaches the schedule at the share it was collected at."""
    from dexshare.agents import load_agent
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.learn.loop import JointLearning, JointLearningConfig

    cfg = JointLearningConfig(
        task="gripper_drawer",
        operator="expert",
        rounds=2,
        episodes=4,
        gamma="outcome",
        train_steps=100,
        finetune_steps=50,
        horizon=40,
        eval_gammas=(0.0,),
        eval_episodes=2,
        eval_every_round=False,
    )
    jl = JointLearning(cfg, tmp_path, progress=False)
    res = jl.run()
    ds = DexshareDataset(tmp_path / "dataset")
    arbitration = res.rounds[-1].arbitration
    assert arbitration is not None
    gammas = [ds.episodes[i].extra["gamma_requested_mean"] for i in range(ds.num_episodes)]
    wins = [ds.episodes[i].success for i in range(ds.num_episodes)]
    for j, arm in enumerate(arbitration["arms"]):
        at = [w for g, w in zip(gammas, wins, strict=True) if g == arm]
        assert arbitration["trials"][j] == len(at), (arm, gammas)
        assert arbitration["successes"][j] == sum(at)
    assert sum(arbitration["trials"]) == 8
    saved = json.loads(jl.schedule_path.read_text())
    assert saved["trials"] == arbitration["trials"]
    assert saved["agent_weights_digest"] == load_agent(tmp_path / "agent").weights_digest()
    stats = res.rounds[-1].eval["outcome"]
    k_step = 1.0 / jl.agent.config.diffusion_steps  # the blend's effective share is k / K, k = round(γ K)
    assert abs(stats.gamma_mean - arbitration["chosen"]) <= k_step / 2 + 1e-9
