"""Data-parallel training check: run one (or a few) DDP optimisation steps and save the result.

Launch with torchrun (2 CPU processes on gloo)::

    python -m torch.distributed.run --standalone --nproc_per_node 2 -m dexshare.agents.ddp_check --out DIR

Every rank fits the same :func:`check_agent` on the same :func:`check_data` (``--steps`` steps), then
finetunes it for ``--finetune-steps`` more; rank 0 saves both checkpoints, to ``DIR/fit`` and
``DIR/finetune``. ``tests/test_ddp.py`` compares them with the same calls in one process (same global
batches): the parameters must agree to 1e-5.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from dexshare.agents.diffusion import DiffusionAgent, DiffusionConfig
from dexshare.agents.synthetic import smooth_demos


def check_data() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The small dataset of the check: 4 smooth random episodes of 50 steps, 6-D states, 4-D actions."""
    return smooth_demos(episodes=4, length=50, state_dim=6, action_dim=4, seed=3)


def check_agent(steps: int) -> DiffusionAgent:
    """The agent of the check: width 128, lr 1e-3, global batch 64, ``steps`` steps, no warm-up.

    (The method's network and rate, below the defaults, so that float32 summation-order differences between the
    all-reduced and the single-process gradients stay far below the gap of a wrong batch split.)
    """
    return DiffusionAgent(DiffusionConfig(hidden=128, lr=1e-3, batch_size=64, steps=steps, warmup_steps=0, seed=5))


def main() -> None:
    """Entry point of ``python -m dexshare.agents.ddp_check``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder for rank 0's checkpoint")
    parser.add_argument("--steps", type=int, default=1, help="optimisation steps of the fit")
    parser.add_argument("--finetune-steps", type=int, default=2, help="optimisation steps of the finetune")
    args = parser.parse_args()
    agent = check_agent(args.steps)
    rank = int(os.environ.get("RANK", "0"))
    out = Path(args.out)
    for name, call in (
        ("fit", lambda: agent.fit(*check_data())),
        ("finetune", lambda: agent.finetune(*check_data(), steps=args.finetune_steps)),
    ):
        result = call()
        if rank == 0:  # loss_last is rank 0's loss on its half of the global batch
            agent.save(out / name)
            info = {"world_size": result.world_size, "steps": result.steps, "loss_last": result.loss_last}
            (out / name / "ddp_result.json").write_text(json.dumps(info))
    import torch.distributed as dist

    if dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()


if __name__ == "__main__":
    main()
