"""The scripted experts are policies of the observation (real MuJoCo physics on every registered task)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from dexshare.errors import DexshareError, ExpertInputError
from dexshare.sim import list_tasks, make
from dexshare.sim.experts import ReactiveExpert, random_steps, with_wrist

TASKS = list_tasks()


@pytest.fixture(scope="module")
def built() -> dict:
    return {}


def get(built: dict, name: str):
    if name not in built:
        built[name] = make(name)
    return built[name]


def rollout(task, expert, seed: int, perturb: int = 0, steps: int | None = None, executed: list | None = None):
    """(obs, info) pairs along an expert episode, after ``perturb`` random steps; the final info.

    ``executed``, if given, receives ``(obs, action)`` for every step: the observation and the action the expert
    gave for it and the task then executed.
    """
    obs, info = task.reset(seed)
    expert.reset()
    seen = []
    done = False
    if perturb:
        obs, info, done = random_steps(task, perturb, np.random.default_rng([seed, 7]))
    for _ in range(steps or task.horizon):
        if done:
            break
        seen.append(obs)
        try:
            action = expert.act(obs, info)
        except ExpertInputError:  # the scene left the task (an object off the table): a failed episode
            return seen, {**info, "success": False}
        if executed is not None:
            executed.append((np.array(obs, copy=True), np.array(action, copy=True)))
        obs, _, terminated, truncated, info = task.step(action)
        done = terminated or truncated
    return seen, info


def history_dependent_steps(task, expert, seed: int, perturb: int) -> tuple[int, list[int]]:
    """Over one whole episode: (steps executed, the steps whose executed action a fresh expert would not give).

    A fresh expert (no history) is asked the observation of every step, with no info; the action it gives must
    be the one the rollout's expert gave and the task executed.
    """
    executed: list = []
    rollout(task, expert, seed, perturb, executed=executed)
    return len(executed), [
        i for i, (obs, action) in enumerate(executed) if not np.array_equal(task.make_expert().act(obs), action)
    ]


class _CountingExpert:
    """Planted defect: the task's expert, but its action halves once it has been called 20 times in an episode."""

    def __init__(self, task):
        self.inner, self.calls = task.make_expert(), 0

    def reset(self):
        self.inner.reset()
        self.calls = 0

    def act(self, obs, info=None):
        self.calls += 1
        action = np.array(self.inner.act(obs, info), dtype=float)
        return action * (0.5 if self.calls > 20 else 1.0)


@pytest.mark.parametrize("name", TASKS)
def test_the_expert_is_a_function_of_the_observation(name, built):
    # The Markov test: along whole episodes (from the task's start and from a perturbed start) every action the
    # expert gave, and the task executed, is the action of a fresh expert given the same observation and no info.
    task = get(built, name)
    expert = task.make_expert()
    assert isinstance(expert, ReactiveExpert)
    for seed, perturb in ((0, 0), (1, 12)):
        steps, differing = history_dependent_steps(task, expert, seed, perturb)
        assert steps > 10
        assert differing == [], (name, seed, differing[:5])


def test_the_markov_check_fails_on_an_expert_with_a_step_counter(built):
    """Planted defect: an expert with a step counter; its executed actions differ from a fresh expert's."""
    task = get(built, "gripper_drawer")
    steps, differing = history_dependent_steps(task, _CountingExpert(task), 0, 0)
    assert steps > 20 and differing and differing[0] == 20


@pytest.mark.parametrize("name", TASKS)
def test_the_expert_recovers_from_a_perturbed_start(name, built):
    task = get(built, name)
    expert = task.make_expert()
    rng = np.random.default_rng(3)
    wins = 0
    seeds = (10, 11, 12)
    for seed in seeds:
        _, info = rollout(task, expert, seed, perturb=int(rng.integers(5, 21)))
        wins += bool(info["success"])
    assert wins >= len(seeds) - 1, (name, wins)


@pytest.mark.parametrize("name", TASKS)
def test_bad_observations_raise_a_named_error(name, built):
    task = get(built, name)
    expert = task.make_expert()
    obs, _ = task.reset(0)
    bad = obs.copy()
    bad[0] = np.nan
    with pytest.raises(ExpertInputError, match="wrist_pos") as err:
        expert.act(bad)
    assert isinstance(err.value, DexshareError) and isinstance(err.value, ValueError)
    point = expert.points[0]
    names = [n for n, _ in task.spec.obs_layout]
    at = sum(k for n, k in task.spec.obs_layout[: names.index(point)])
    far = obs.copy()
    far[at] = 5.0
    with pytest.raises(ExpertInputError, match=f"{point}.*workspace box.*valid"):
        expert.act(far)
    with pytest.raises(ExpertInputError, match="shape"):
        expert.act(obs[:-1])
    with pytest.raises(ExpertInputError, match="numbers"):
        expert.act("abc")


def test_with_wrist_moves_the_wrist_and_its_relative_points():
    task = make("gripper_pick_place")
    obs, _ = task.reset(0)
    assert np.array_equal(with_wrist(obs, task.spec, obs[:3].astype(float)), obs)
    moved = with_wrist(obs, task.spec, obs[:3] + np.array([0.01, 0.0, -0.02]))
    names = [n for n, _ in task.spec.obs_layout]
    ends = np.cumsum([k for _, k in task.spec.obs_layout])
    seg = {n: slice(e - k, e) for n, (_, k), e in zip(names, task.spec.obs_layout, ends, strict=True)}
    np.testing.assert_allclose(moved[seg["wrist_pos"]], obs[seg["wrist_pos"]] + [0.01, 0.0, -0.02], atol=1e-6)
    np.testing.assert_allclose(
        moved[seg["cube_pos_from_wrist"]], moved[seg["cube_pos"]] - moved[seg["wrist_pos"]], atol=1e-6
    )
    assert np.array_equal(moved[seg["cube_pos"]], obs[seg["cube_pos"]])


def test_bench_experts_reports_the_perturbed_success():
    import json

    from click.testing import CliRunner

    from dexshare.cli import main

    args = ["bench", "experts", "--task", "gripper_drawer", "--episodes", "2", "--perturb-steps", "5-8", "--json"]
    out = CliRunner().invoke(main, args)
    assert out.exit_code == 0, out.output
    row = json.loads(out.output)["tasks"][0]
    for key in ("task", "success", "horizon", "mean_steps", "steps_per_s", "episode_s_max", "sim_warnings"):
        assert key in row
    assert row["perturb_steps"] == [5, 8] and row["success_perturbed"] in (0.0, 0.5, 1.0)  # k of the 2 episodes
    bad = CliRunner().invoke(main, ["bench", "experts", "--task", "gripper_drawer", "--perturb-steps", "9-3"])
    assert bad.exit_code != 0 and "A-B" in bad.output
