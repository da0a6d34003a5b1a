"""The optimisation settings every agent shares (:class:`TrainConfig`); each agent's config subclasses it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from dexshare.agents._arrays import is_idle_window, is_smoothing_window
from dexshare.errors import InvalidFieldError

__all__ = ["TrainConfig"]


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings shared by every agent (a subclass adds its network's).

    Attributes:
        hidden: width of the hidden layers.
        layers: number of linear layers of the MLP (>= 2), or of LSTM layers for BC-RNN (>= 1).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        batch_size: the *global* batch (split across processes under DDP).
        steps: optimisation steps of :meth:`Agent.fit`.
        finetune_steps: optimisation steps of :meth:`Agent.finetune`.
        warmup_steps: linear learning-rate warm-up at the start of every fit / finetune call.
        lr_schedule: ``constant`` (after the warm-up; the EMA smooths the weights) or ``cosine`` (decays to 10 %
            of lr over the call).
        ema_decay: decay of the exponential moving average of the weights used for inference (0 = off);
            the effective decay warms up as min(ema_decay, (1 + t) / (10 + t)) over the steps t trained.
        seed: seeds the weights' initialisation, the batches and the agent's own sampling stream.
        state_min_range: the least half-range of each state dimension's normaliser, in the state's units: a
            dimension that barely varies in the data (a resting object's height, the tilt components of a flat
            object's quaternion) is normalised over ``centre ± state_min_range``, so that a small deviation at
            run time stays a small input instead of a huge one; 0 = the data's own range.
        action_smoothing: odd window [steps] of a centred moving average of each episode's actions before every
            fit / finetune (normalisers fitted on the result; the caller's data unchanged); 0 or 1 = none.
        idle_window: drop the demonstrator's pauses from the training samples (0 = keep every frame): a frame
            that starts ``idle_window`` frames in which the commanded wrist moves less than ``idle_move_m``,
            turns less than ``idle_turn_rad`` and the fingers change by less than ``idle_fingers`` of their
            demonstrated range is a pause frame; of each run of pause frames the first ``idle_keep`` are kept
            (:func:`~dexshare.agents._arrays.active_frames`). The state history and action-chunk windows are
            built from the whole episodes first, so a kept sample's history is the one it was demonstrated in.
            The normalisers are fitted on every frame.
        idle_move_m, idle_turn_rad, idle_fingers, idle_keep: the thresholds of ``idle_window`` [m], [rad],
            [fraction of each finger dimension's range], [frames].
        num_threads: torch intra-op threads while training (restored afterwards); 0 = leave torch's setting.
            The default 1 suits these small networks, whose steps are too short to split over threads; scale
            out with processes (DDP) instead.

    """

    hidden: int = 128
    layers: int = 4
    lr: float = 1e-3
    weight_decay: float = 0.0
    batch_size: int = 256
    steps: int = 10000
    finetune_steps: int = 2000
    warmup_steps: int = 50
    lr_schedule: Literal["cosine", "constant"] = "constant"
    ema_decay: float = 0.995
    seed: int = 0
    state_min_range: float = 0.05
    action_smoothing: int = 0
    idle_window: int = 0
    idle_move_m: float = 0.02
    idle_turn_rad: float = 0.1
    idle_fingers: float = 0.05
    idle_keep: int = 2
    num_threads: int = 1

    def __post_init__(self) -> None:
        ints = {"hidden": 1, "batch_size": 1, "steps": 1, "layers": 1, "finetune_steps": 0, "warmup_steps": 0}
        for name, lo in (ints | {"num_threads": 0, "action_smoothing": 0, "idle_keep": 0}).items():
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < lo:
                raise InvalidFieldError(name, v, f"an integer >= {lo}")
        if not (isinstance(self.lr, (int, float)) and 0 < self.lr < 1):
            raise InvalidFieldError("lr", self.lr, "a number in (0, 1)")
        if not (isinstance(self.weight_decay, (int, float)) and self.weight_decay >= 0):
            raise InvalidFieldError("weight_decay", self.weight_decay, "a number >= 0")
        if self.lr_schedule not in ("cosine", "constant"):
            raise InvalidFieldError("lr_schedule", self.lr_schedule, "one of 'constant', 'cosine'")
        if not (isinstance(self.ema_decay, (int, float)) and 0 <= self.ema_decay < 1):
            raise InvalidFieldError("ema_decay", self.ema_decay, "a number in [0, 1) (0 = no EMA)")
        floor = self.state_min_range
        if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not (np.isfinite(floor) and floor >= 0):
            raise InvalidFieldError("state_min_range", floor, "a finite number >= 0 (0 = the data's range)")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise InvalidFieldError("seed", self.seed, "an integer")
        if not is_smoothing_window(self.action_smoothing):
            raise InvalidFieldError("action_smoothing", self.action_smoothing, "0 (none) or an odd window >= 1")
        if not is_idle_window(self.idle_window):
            raise InvalidFieldError("idle_window", self.idle_window, "0 (keep every frame) or an integer >= 2 [frames]")
        for name in ("idle_move_m", "idle_turn_rad", "idle_fingers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v > 0):
                raise InvalidFieldError(name, v, "a finite number > 0")
