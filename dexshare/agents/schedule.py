"""The DDPM noise schedule and the coefficient tables of its reverse steps (numpy, float64).

Notation (Ho et al. 2020), steps k = 1 .. K: ``beta[k]``, ``alpha[k] = 1 - beta[k]``,
``alpha_bar[k] = prod_{j <= k} alpha[j]`` and ``alpha_bar[0] = 1``. The forward marginal is
``x_k = sqrt(alpha_bar[k]) x_0 + sqrt(1 - alpha_bar[k]) eps``. Arrays are indexed by k (index 0 is the clean
sample), so every table has K + 1 entries.

A reverse step from x_k with the network's noise estimate e is written the same way for DDPM and DDIM:

    x0_hat  = clip(a[k] * x_k - b[k] * e, -1, 1)      (clipping optional)
    x_{k-1} = c0[k] * x0_hat + ck[k] * x_k + sigma[k] * z,     z ~ N(0, I)

DDPM uses the posterior q(x_{k-1} | x_k, x0_hat) (sigma^2 = beta_tilde). DDIM (eta = 0) is deterministic:
x_{k-1} = sqrt(alpha_bar[k-1]) x0_hat + sqrt(1 - alpha_bar[k-1]) e', with e' the noise implied by the clipped
x0_hat, which is again linear in (x0_hat, x_k), with sigma = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dexshare.errors import UnknownChoiceError

SCHEDULES = ("sigmoid", "linear", "cosine")


def make_betas(kind: str, steps: int, beta_start: float, beta_end: float) -> np.ndarray:
    """The (K,) betas of a schedule: ``sigmoid`` (the method's), ``linear`` or ``cosine`` (capped at beta_end)."""
    if kind == "sigmoid":
        x = np.linspace(-6.0, 6.0, steps)
        return 1.0 / (1.0 + np.exp(-x)) * (beta_end - beta_start) + beta_start
    if kind == "linear":
        return np.linspace(beta_start, beta_end, steps)
    if kind == "cosine":
        t = np.linspace(0.0, 1.0, steps + 1)
        f = np.cos((t + 0.008) / 1.008 * np.pi / 2) ** 2
        return np.clip(1.0 - f[1:] / f[:-1], beta_start, beta_end)
    raise UnknownChoiceError("beta schedule", kind, SCHEDULES)


@dataclass(frozen=True)
class NoiseSchedule:
    """The K-step schedule and its reverse-step tables (all float64, indexed by k = 0 .. K).

    Args:
        betas: (K,) the noise variances of steps 1 .. K.

    """

    betas: np.ndarray
    alpha_bar: np.ndarray = field(init=False)
    a: np.ndarray = field(init=False)
    b: np.ndarray = field(init=False)
    ddpm_c0: np.ndarray = field(init=False)
    ddpm_ck: np.ndarray = field(init=False)
    ddpm_sigma: np.ndarray = field(init=False)
    ddim_c0: np.ndarray = field(init=False)
    ddim_ck: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        beta = np.concatenate([[0.0], np.asarray(self.betas, dtype=np.float64)])
        alpha = 1.0 - beta
        ab = np.cumprod(alpha)
        ab_prev = np.concatenate([[1.0], ab[:-1]])
        with np.errstate(divide="ignore", invalid="ignore"):
            a = 1.0 / np.sqrt(ab)
            b = np.sqrt(1.0 - ab) / np.sqrt(ab)
            c0 = np.sqrt(ab_prev) * beta / (1.0 - ab)
            ck = np.sqrt(alpha) * (1.0 - ab_prev) / (1.0 - ab)
            var = (1.0 - ab_prev) / (1.0 - ab) * beta
            # DDIM: x_{k-1} = sqrt(ab_prev) x0 + sqrt(1 - ab_prev) (x_k - sqrt(ab) x0) / sqrt(1 - ab)
            r = np.sqrt(1.0 - ab_prev) / np.sqrt(1.0 - ab)
            ddim_c0 = np.sqrt(ab_prev) - r * np.sqrt(ab)
        # index 0 is the clean sample: no reverse step starts there.
        for arr, v in ((a, 1.0), (b, 0.0), (c0, 1.0), (ck, 0.0), (var, 0.0), (r, 0.0), (ddim_c0, 1.0)):
            arr[0] = v
        for name, arr in (
            ("alpha_bar", ab),
            ("a", a),
            ("b", b),
            ("ddpm_c0", c0),
            ("ddpm_ck", ck),
            ("ddpm_sigma", np.sqrt(np.maximum(var, 0.0))),
            ("ddim_c0", ddim_c0),
            ("ddim_ck", r),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def steps(self) -> int:
        """K, the number of diffusion steps."""
        return int(self.betas.shape[0])

    def coefficients(self, deterministic: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(c0, ck, sigma) tables of the reverse step: DDPM (stochastic) or DDIM with eta = 0 (deterministic)."""
        if deterministic:
            return self.ddim_c0, self.ddim_ck, np.zeros_like(self.ddim_c0)
        return self.ddpm_c0, self.ddpm_ck, self.ddpm_sigma

    def diffuse(self, x0: np.ndarray, k: np.ndarray | int, noise: np.ndarray) -> np.ndarray:
        """Closed-form forward diffusion to step k: sqrt(alpha_bar[k]) x0 + sqrt(1 - alpha_bar[k]) noise."""
        if isinstance(k, (int, np.integer)):
            ab = float(self.alpha_bar[k])
            return math.sqrt(ab) * x0 + math.sqrt(1.0 - ab) * noise
        abk = self.alpha_bar[np.asarray(k)][..., None]
        return np.sqrt(abk) * x0 + np.sqrt(1.0 - abk) * noise
