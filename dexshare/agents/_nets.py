"""The torch networks of the agents (imported only when an agent builds or trains its network)."""

from __future__ import annotations

import itertools
import math

import torch
from torch import nn


def sinusoidal(k: torch.Tensor, dim: int) -> torch.Tensor:
    """(B,) integer steps -> (B, dim) sinusoidal embedding (Vaswani et al.; as in Diffusion Policy)."""
    half = dim // 2
    freq = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / max(half - 1, 1))
    arg = k.to(torch.float32)[:, None] * freq[None, :]
    return torch.cat([torch.sin(arg), torch.cos(arg)], dim=-1)


class DenoiserMLP(nn.Module):
    """The noise-prediction network eps(x_k, k, cond) of :class:`~dexshare.agents.DiffusionAgent`.

    The step k passes through a sinusoidal embedding and a two-layer softplus MLP (the step embedding); the
    main network is an MLP of ``layers`` linear layers (``layers - 1`` softplus hidden layers of ``hidden``)
    on the concatenation [x_k, cond, emb(k)].
    """

    def __init__(self, x_dim: int, cond_dim: int, hidden: int, layers: int, emb_dim: int) -> None:
        super().__init__()
        self.emb_dim = emb_dim
        self.step_mlp = nn.Sequential(nn.Linear(emb_dim, emb_dim), nn.Softplus(), nn.Linear(emb_dim, emb_dim))
        dims = [x_dim + cond_dim + emb_dim] + [hidden] * (layers - 1) + [x_dim]
        self.linears = nn.ModuleList(nn.Linear(i, o) for i, o in itertools.pairwise(dims))

    def step_embedding(self, k: torch.Tensor) -> torch.Tensor:
        """(B,) steps (0-based network index) -> (B, emb_dim)."""
        return self.step_mlp(sinusoidal(k, self.emb_dim))

    def forward(self, x: torch.Tensor, k: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """Predicted noise (B, X) from x (B, X), k (B,) long and cond (B, C)."""
        h = torch.cat([x, cond, self.step_embedding(k)], dim=-1)
        for i, lin in enumerate(self.linears):
            h = lin(h)
            if i < len(self.linears) - 1:
                h = torch.nn.functional.softplus(h)
        return h


class MLP(nn.Module):
    """A softplus MLP: ``layers`` linear layers, ``hidden`` wide."""

    def __init__(self, in_dim: int, out_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        dims = [in_dim] + [hidden] * (layers - 1) + [out_dim]
        mods: list[nn.Module] = []
        for i, (a, b) in enumerate(itertools.pairwise(dims)):
            mods.append(nn.Linear(a, b))
            if i < len(dims) - 2:
                mods.append(nn.Softplus())
        self.net = nn.Sequential(*mods)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, in) -> (B, out)."""
        return self.net(x)


class LSTMPolicy(nn.Module):
    """An LSTM over a history of states (B, T, S) followed by a linear head on every step's output."""

    def __init__(self, state_dim: int, action_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        self.lstm = nn.LSTM(state_dim, hidden, num_layers=layers, batch_first=True)
        self.head = nn.Linear(hidden, action_dim)

    def forward(
        self, s: torch.Tensor, hc: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """Actions (B, T, D) and the final LSTM state from states s (B, T, S)."""
        out, hc_new = self.lstm(s, hc)
        return self.head(out), hc_new
