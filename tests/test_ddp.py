"""DDP: 2 CPU processes on gloo (torchrun) give the same parameters as one process on the same global batch."""

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np

from dexshare.agents import Agent
from dexshare.agents.ddp_check import check_agent, check_data


def _params(agent):
    out = {f"net.{k}": v.detach().numpy().copy() for k, v in agent._net.state_dict().items()}
    out |= {f"ema.{k}": v.detach().numpy().copy() for k, v in agent._ema.state_dict().items()}
    return out


def _worst(a, b):
    assert a.keys() == b.keys()
    return max(float(np.max(np.abs(a[k] - b[k]))) for k in a)


def test_ddp_matches_single_process_steps(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR")}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2"]
    cmd += ["-m", "dexshare.agents.ddp_check", "--out", str(tmp_path), "--steps", "1", "--finetune-steps", "2"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    for name in ("fit", "finetune"):
        assert json.loads((tmp_path / name / "ddp_result.json").read_text())["world_size"] == 2

    single = check_agent(1)
    s, a, e = check_data()
    single.fit(s, a, e)
    assert _worst(_params(Agent.load(tmp_path / "fit")), _params(single)) < 1e-5  # one optimisation step
    single.finetune(s, a, e, steps=2)
    assert _worst(_params(Agent.load(tmp_path / "finetune")), _params(single)) < 1e-5  # and two more

    # the comparison can fail: one process on only half of the global batch ends elsewhere
    half = type(single)(replace(single.config, batch_size=single.config.batch_size // 2))
    half.fit(s, a, e)
    assert _worst(_params(Agent.load(tmp_path / "fit")), _params(half)) > 1e-4
