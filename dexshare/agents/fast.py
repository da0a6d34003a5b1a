"""A numpy inference path for the diffusion agent's reverse process (no torch per-call overhead).

The torch network is exported once: weights pre-transposed, the first layer split into its x, cond and
step-embedding blocks, the step-embedding block (plus the first bias) precomputed as a (K + 1, H) table,
and the last layer folded with the per-step coefficient of x0_hat = a[k] x_k - b[k] eps. A reverse run of
k steps is then ~20 small numpy operations per step. It is checked against the torch path to 1e-5 in the
tests (``tests/test_agents_fast.py``).
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from dexshare.agents.schedule import NoiseSchedule


def _softplus_fast(h: np.ndarray) -> None:
    """In place log(1 + exp(h)); overflows to inf above ~88 (float32), detected by the caller."""
    np.exp(h, out=h)
    np.log1p(h, out=h)


def _softplus_safe(h: np.ndarray) -> None:
    np.logaddexp(0.0, h, out=h)


class FastDenoiser:
    """The reverse process of a :class:`~dexshare.agents._nets.DenoiserMLP` in numpy.

    Args:
        net: the torch network (its current weights are copied; rebuild after training).
        schedule: the agent's noise schedule.
        clip_sample: clip x0_hat at every step (as the torch path does) to [clip_low, clip_high].
        dtype: ``float32`` (fast) or ``float64``.
        clip_low, clip_high: (X,) the normalised box x0_hat is clipped to, per component; default [-1, 1].

    """

    def __init__(
        self,
        net: Any,
        schedule: NoiseSchedule,
        *,
        clip_sample: bool,
        dtype: str = "float32",
        clip_low: np.ndarray | None = None,
        clip_high: np.ndarray | None = None,
    ) -> None:
        import torch

        self.dtype = np.dtype(dtype)
        self.schedule = schedule
        self.clip_sample = clip_sample
        K = schedule.steps
        lins = list(net.linears)
        x_dim = lins[-1].out_features
        emb_dim = net.emb_dim
        with torch.no_grad():
            w1 = lins[0].weight.double().numpy().T  # (X + C + E, H)
            b1 = lins[0].bias.double().numpy()
            cond_dim = w1.shape[0] - x_dim - emb_dim
            emb = net.step_embedding(torch.arange(K + 1)).double().numpy()  # (K + 1, E)
            self.w_x = w1[:x_dim].astype(self.dtype)
            self.w_c = w1[x_dim : x_dim + cond_dim].astype(self.dtype)
            self.step_table = (emb @ w1[x_dim + cond_dim :] + b1).astype(self.dtype)  # (K + 1, H)
            self.mid = [
                (lin.weight.double().numpy().T.astype(self.dtype).copy(), lin.bias.double().numpy().astype(self.dtype))
                for lin in lins[1:-1]
            ]
            w_last = lins[-1].weight.double().numpy().T  # (H, X)
            b_last = lins[-1].bias.double().numpy()
        H = w1.shape[1]
        # middle layers with the bias as an extra input row (the input buffers carry a constant 1 column)
        self.mid_aug = [np.vstack([w, b[None, :]]).astype(self.dtype) for w, b in self.mid]
        # the last layer, per step k and reverse kind, fused with x0_hat = a x - b eps and with c0 (> 0):
        # c0 * x0_hat = [h, 1, x] @ c0 * [[-b W_last], [-b b_last], [a I]], so the clip becomes [c0 lo, c0 hi].
        self.last_aug: dict[bool, np.ndarray] = {}
        for det in (False, True):
            c0 = schedule.coefficients(det)[0]
            tab = np.empty((K + 1, H + 1 + x_dim, x_dim))
            for k in range(K + 1):
                tab[k, :H] = -schedule.b[k] * w_last
                tab[k, H] = -schedule.b[k] * b_last
                tab[k, H + 1 :] = schedule.a[k] * np.eye(x_dim)
                tab[k] *= c0[k]
            self.last_aug[det] = tab.astype(self.dtype)
        self.tables = {det: tuple(t.astype(self.dtype) for t in schedule.coefficients(det)) for det in (False, True)}
        lo = -np.ones(x_dim) if clip_low is None else np.asarray(clip_low, dtype=np.float64).reshape(x_dim)
        hi = np.ones(x_dim) if clip_high is None else np.asarray(clip_high, dtype=np.float64).reshape(x_dim)
        # (K + 1, X) per reverse kind: the clip box scaled by c0[k] (c0 > 0, so the order is kept)
        self.clip_tables = {
            det: tuple((schedule.coefficients(det)[0][:, None] * b[None, :]).astype(self.dtype) for b in (lo, hi))
            for det in (False, True)
        }
        self.x_dim, self.cond_dim, self.hidden = x_dim, cond_dim, H
        self._local = threading.local()

    def run(
        self,
        x: np.ndarray,
        k: int | np.ndarray,
        cond: np.ndarray,
        z: np.ndarray | None,
        *,
        deterministic: bool,
    ) -> np.ndarray:
        """Reverse from x_k (B, X) to x_0, conditioned on normalised ``cond`` (B, C).

        Args:
            x: (B, X) the normalised sample at step k.
            k: the start step, an int in 0 .. K or a (B,) array (rows with a smaller k stay put until their step).
            cond: (B, C) the normalised condition.
            z: (k_max, B, X) standard normal draws, ``z[j - 1]`` used by the step j -> j - 1; ``None`` if
                deterministic.
            deterministic: DDIM (eta = 0) instead of DDPM.

        Returns:
            (B, X) float64 x_0.

        """
        with np.errstate(over="ignore", invalid="ignore"):
            out = self._run(x, k, cond, z, deterministic, _softplus_fast)
        if not math.isfinite(float(out.sum())) and not np.all(np.isfinite(out)):
            # exp overflowed in a softplus: redo this call with the safe form
            out = self._run(x, k, cond, z, deterministic, _softplus_safe)
        return out

    def _buffers(self, B: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[Any], np.ndarray]:
        """Work buffers for a batch of B, cached per thread (so concurrent callers never share them)."""
        cache = getattr(self._local, "buffers", None)
        if cache is None:
            cache = self._local.buffers = {}
        if B not in cache:
            H, X, dt = self.hidden, self.x_dim, self.dtype
            # u = [h_last (H), 1, x (X)]: the input of the fused last layer; x lives inside it
            u = np.ones((B, H + 1 + X), dt)
            bufs = [np.ones((B, H + 1), dt), np.ones((B, H + 1), dt)]  # column H stays 1 (the bias input)
            n_mid = len(self.mid_aug)
            # layer i (0 = first) writes into outs[i][:, :H]; the last hidden layer writes into u
            outs = [bufs[i % 2] for i in range(n_mid)] + [u]
            views = [o[:, :H] for o in outs]
            mids = [(outs[i], self.mid_aug[i], views[i + 1]) for i in range(n_mid)]
            cache[B] = (u, u[:, H + 1 :], views[0], mids, np.empty((B, X), dt))
            if len(cache) > 8:
                cache.pop(next(iter(cache)))
        return cache[B]

    def _run(self, x_in: Any, k: Any, cond: Any, z: Any, deterministic: bool, softplus: Any) -> np.ndarray:
        dt = self.dtype
        per_row = np.ndim(k) > 0
        k_max = int(np.max(k)) if per_row else int(k)
        if k_max == 0:
            return np.array(x_in, dtype=np.float64)
        B = x_in.shape[0]
        _c0, ck, sigma = self.tables[deterministic]
        last = self.last_aug[deterministic]
        # state block of the first layer once, plus the per-step table: (k_max, B, H)
        pre = (cond.astype(dt) @ self.w_c)[None, :, :] + self.step_table[1 : k_max + 1, None, :]
        noise = None if deterministic or z is None else (sigma[1 : k_max + 1, None, None] * z.astype(dt))
        u, x, first_out, mids, x0 = self._buffers(B)
        x[...] = x_in
        k_rows = np.asarray(k)[:, None] if per_row else None
        w_x, clip = self.w_x, self.clip_sample
        ckl = ck.tolist()  # python floats: cheaper to index, and keep float32 arrays float32
        clip_lo, clip_hi = self.clip_tables[deterministic]
        for j in range(k_max, 0, -1):
            np.matmul(x, w_x, out=first_out)
            first_out += pre[j - 1]
            softplus(first_out)
            for src, w, dst in mids:
                np.matmul(src, w, out=dst)
                softplus(dst)
            np.matmul(u, last[j], out=x0)  # = c0[j] * x0_hat before clipping
            if clip:
                np.minimum(x0, clip_hi[j], out=x0)
                np.maximum(x0, clip_lo[j], out=x0)
            if k_rows is not None:
                x_prev = x.copy()
            x *= ckl[j]
            x += x0
            if noise is not None:
                x += noise[j - 1]
            if k_rows is not None:
                x[...] = np.where(k_rows >= j, x, x_prev)
        return x.astype(np.float64)
