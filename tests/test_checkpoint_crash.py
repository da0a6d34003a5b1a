"""Agent checkpoints under SIGKILL and concurrent reads: never a loadable checkpoint mixing two saves.

A child process saves two different agents (different config seeds and weights) in turn into one folder; the
parent loads that folder while the child writes, and again after killing it with SIGKILL at a random moment.
Every load either raises a :class:`CheckpointError` or gives an agent whose weights are those of the save its
config came from. ``DEXSHARE_CRASH_KILLS`` sets the number of kills (default 3).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _small_agents import small_data

from dexshare.agents import BCAgent, BCConfig, load_agent
from dexshare.errors import CheckpointError

ROOT = Path(__file__).resolve().parents[1]
KILLS = int(os.environ.get("DEXSHARE_CRASH_KILLS", "3"))
CHILD = """
import sys
from dexshare.agents import load_agent
agents = [load_agent(sys.argv[1]), load_agent(sys.argv[2])]
print("ready", flush=True)
i = 0
while True:
    agents[i % 2].save(sys.argv[3])
    i += 1
"""


@pytest.fixture(scope="module")
def two_agents(tmp_path_factory):
    s, a, e = small_data()
    out = {}
    base = tmp_path_factory.mktemp("agents")
    for seed in (0, 1):
        agent = BCAgent(BCConfig(steps=5, hidden=256, batch_size=32, seed=seed))
        agent.fit(s, a, e)
        out[seed] = (agent, agent.save(base / f"seed{seed}"))
    return out, s[:5]


def _check_load(path, expected, probe) -> str:
    """``"ok"`` (consistent agent) or ``"error"`` (a CheckpointError); fails on a mixed checkpoint."""
    try:
        agent = load_agent(path)
    except CheckpointError:
        return "error"
    reference = expected[agent.config.seed][0]
    assert np.array_equal(agent.act(probe), reference.act(probe)), "config of one save, weights of another"
    return "ok"


def test_sigkill_during_saves_never_leaves_a_mixed_checkpoint(two_agents, tmp_path):
    expected, probe = two_agents
    target = tmp_path / "ckpt"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    rng = np.random.default_rng(0)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(KILLS):
        child = subprocess.Popen(
            [sys.executable, "-c", CHILD, str(expected[0][1]), str(expected[1][1]), str(target)],
            stdout=subprocess.PIPE,
            env=env,
        )
        try:
            assert child.stdout is not None and child.stdout.readline().strip() == b"ready"
            deadline = time.monotonic() + rng.uniform(0.2, 0.6)
            while time.monotonic() < deadline:  # reads during writes
                if target.exists():
                    outcomes[_check_load(target, expected, probe)] += 1
        finally:
            child.send_signal(signal.SIGKILL)
            child.wait()
        outcomes[_check_load(target, expected, probe)] += 1  # the state the kill left
    print(f"loads during and after {KILLS} SIGKILLs: {outcomes}")
    assert outcomes["ok"] >= KILLS, outcomes
    # the folder stays usable: a new save replaces it and removes what killed saves left beside it
    expected[0][0].save(target)
    assert _check_load(target, expected, probe) == "ok"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt"]
