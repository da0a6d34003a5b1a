"""Joining the torch.distributed process group of a ``torchrun`` launch (data-parallel training)."""

from __future__ import annotations


def distributed_context() -> tuple[int, int]:
    """(world_size, rank): joins the torch.distributed process group when launched by ``torchrun``."""
    import os

    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 1, 0
    import torch.distributed as dist

    if not dist.is_initialized():
        import torch

        dist.init_process_group(backend="nccl" if torch.cuda.is_available() else "gloo")
    return dist.get_world_size(), dist.get_rank()
