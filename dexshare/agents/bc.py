"""Behaviour-cloning baselines with the agents' fit / act / save / load API: an MLP and an LSTM (BC-RNN)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.agents._arrays import history_windows
from dexshare.agents.base import AGENTS, Agent, TrainConfig
from dexshare.errors import InvalidFieldError, ShapeMismatchError

if TYPE_CHECKING:
    import torch


@dataclass(frozen=True)
class BCConfig(TrainConfig):
    """Settings of :class:`BCAgent`: the :class:`TrainConfig` fields; ``layers`` linear layers (>= 2)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.layers < 2:
            raise InvalidFieldError("layers", self.layers, "an integer >= 2 (linear layers of the MLP)")


@AGENTS.decorator("bc")
class BCAgent(Agent):
    """Behaviour cloning: a softplus MLP regressing the normalised action on the normalised state (MSE)."""

    kind = "bc"
    config_cls = BCConfig

    def _build_net(self) -> torch.nn.Module:
        from dexshare.agents._nets import MLP

        assert self.state_dim is not None and self.action_dim is not None
        return MLP(self.state_dim, self.action_dim, self.config.hidden, self.config.layers)

    def _dataset(self, s: np.ndarray, a: np.ndarray, ends: np.ndarray) -> dict[str, np.ndarray]:
        return {"s": s, "a": a}

    def _loss(self, net: Any, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        import torch

        return torch.nn.functional.mse_loss(net(batch["s"]), batch["a"])

    def _act(self, state: np.ndarray, rng: np.random.Generator, deterministic: bool) -> np.ndarray:
        import torch

        assert self.state_norm is not None and self.action_norm is not None
        with torch.no_grad():
            s = torch.as_tensor(self.state_norm.normalize(state), dtype=torch.float32)
            y = self.inference_net(s).double().numpy()
        return self.action_norm.unnormalize(y)


@dataclass(frozen=True)
class BCRNNConfig(TrainConfig):
    """Settings of :class:`BCRNNAgent`.

    Attributes:
        layers: LSTM layers (default 2).
        seq_len: length T of the state history the LSTM reads (padded with the episode's first state).

    """

    layers: int = 2
    seq_len: int = 10

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.seq_len, int) or isinstance(self.seq_len, bool) or self.seq_len < 1:
            raise InvalidFieldError("seq_len", self.seq_len, "an integer >= 1")


@AGENTS.decorator("bc_rnn")
class BCRNNAgent(Agent):
    """BC-RNN: an LSTM over the last ``seq_len`` states predicts the current action (MSE on the last step).

    :meth:`act` keeps the history of the states it was given, per batch row; call :meth:`reset` at the start
    of every episode. At the first call after a reset the history is the current state repeated, exactly as
    training pads the start of an episode.
    """

    kind = "bc_rnn"
    config_cls = BCRNNConfig
    stateful = True
    config: BCRNNConfig

    def __init__(self, config: BCRNNConfig | None = None) -> None:
        super().__init__(config)
        self._history: np.ndarray | None = None  # (B, T, S) normalised

    def _build_net(self) -> torch.nn.Module:
        from dexshare.agents._nets import LSTMPolicy

        assert self.state_dim is not None and self.action_dim is not None
        return LSTMPolicy(self.state_dim, self.action_dim, self.config.hidden, self.config.layers)

    def _dataset(self, s: np.ndarray, a: np.ndarray, ends: np.ndarray) -> dict[str, np.ndarray]:
        return {"s": history_windows(s, ends, self.config.seq_len), "a": a}

    def _loss(self, net: Any, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        import torch

        out, _ = net(batch["s"])
        return torch.nn.functional.mse_loss(out[:, -1], batch["a"])

    def reset(self) -> None:
        """Forget the state history (start of an episode)."""
        self._history = None

    def _act(self, state: np.ndarray, rng: np.random.Generator, deterministic: bool) -> np.ndarray:
        import torch

        assert self.state_norm is not None and self.action_norm is not None
        s = self.state_norm.normalize(state)
        if self._history is None:
            self._history = np.repeat(s[:, None, :], self.config.seq_len, axis=1)
        elif self._history.shape[0] != s.shape[0]:
            raise ShapeMismatchError(
                "state", state.shape, [f"a batch of {self._history.shape[0]} (as since the last reset()); reset()"]
            )
        else:
            self._history = np.concatenate([self._history[:, 1:], s[:, None, :]], axis=1)
        with torch.no_grad():
            out, _ = self.inference_net(torch.as_tensor(self._history, dtype=torch.float32))
        return self.action_norm.unnormalize(out[:, -1].double().numpy())
