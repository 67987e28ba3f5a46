"""MPPI solver (the paper's reactive MPC; cuRobo's MPPI MPC is the reference).

The solver only sees a rollout: ``d_action`` and ``cost(actions (d, N, H)) -> (N,)``. Per
cycle: perturb the mean plan with a smooth noise bank (sampled once, or afresh every cycle
with ``resample_noise``), evaluate all particles at once, softmax-weight them with a
temperature, blend the weighted mean into the plan and update a diagonal covariance with a
floor; warm start by shifting the plan one step.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch

from telekit.control.config import MppiConfig

__all__ = ["Rollout", "MPPI", "smooth_noise_bank"]


class Rollout(Protocol):
    d_action: int

    def cost(self, actions: torch.Tensor) -> torch.Tensor:
        """(N,) total cost of (d_action, N, H) action particles."""
        ...


def smooth_noise_bank(d_action: int, particles: int, horizon: int, knots: int, seed: int
                      ) -> np.ndarray:
    """(d, N, H) unit-variance noise, smooth in time: Gaussian knots, cubic-interpolated."""
    rng = np.random.default_rng(seed)
    bank = _catmull_rom(rng.standard_normal((d_action, particles, knots)), horizon)
    return bank / bank.std(axis=(1, 2), keepdims=True)


def _catmull_rom(values: np.ndarray, horizon: int) -> np.ndarray:
    """(..., H) Catmull-Rom interpolation through (..., K) knots spread over the horizon (a
    smooth, local interpolant; linear in the knot values)."""
    knots = values.shape[-1]
    knot_t = np.linspace(0, horizon - 1, knots)
    t = np.arange(horizon)
    seg = np.minimum(np.searchsorted(knot_t, t, side="right") - 1, knots - 2)
    u = (t - knot_t[seg]) / (knot_t[seg + 1] - knot_t[seg])
    padded = np.concatenate([2 * values[..., :1] - values[..., 1:2], values,
                             2 * values[..., -1:] - values[..., -2:-1]], axis=-1)
    p0, p1, p2, p3 = (padded[..., seg + k] for k in range(4))
    return 0.5 * (2 * p1 + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u ** 2
                  + (-p0 + 3 * p1 - 3 * p2 + p3) * u ** 3)


class MPPI:
    """Model Predictive Path Integral control over a smooth noise bank.

    Particle 0 is the zero action, particle 1 the current mean (no noise); the rest are
    ``mean + std ⊙ bank``. Actions are clamped to ±``action_bound``. The bank is sampled once,
    or, with ``config.resample_noise``, afresh every cycle (the same construction, drawn from
    a torch generator seeded with ``config.seed``).

    Attributes:
        mean: (d, H) current plan. std: (d,) diagonal noise standard deviation.
    """

    def __init__(self, config: MppiConfig, rollout: Rollout, action_bound: float,
                 device: str | torch.device = "cpu", dtype: torch.dtype = torch.float32) -> None:
        self.config = config
        self.rollout = rollout
        self.action_bound = action_bound
        self.device = torch.device(device)
        self.dtype = dtype
        d = rollout.d_action
        bank = smooth_noise_bank(d, config.particles, config.horizon, config.noise_knots,
                                 config.seed)
        bank[:, :2] = 0.0
        self._bank = torch.as_tensor(bank, dtype=dtype, device=self.device)
        if config.resample_noise:
            # the interpolation is linear in the knots: (K, H) matrix of the identity's image
            self._knots_to_horizon = torch.as_tensor(
                _catmull_rom(np.eye(config.noise_knots), config.horizon), dtype=dtype,
                device=self.device)
            self._generator = torch.Generator(self.device).manual_seed(config.seed)
        self._zero_mask = torch.ones(1, config.particles, 1, dtype=dtype, device=self.device)
        self._zero_mask[0, 0] = 0.0
        self.reset()

    def reset(self) -> None:
        d, h = self.rollout.d_action, self.config.horizon
        self.mean = torch.zeros(d, h, dtype=self.dtype, device=self.device)
        self.std = torch.full((d,), self.config.init_std_rad_s2, dtype=self.dtype,
                              device=self.device)

    def shift(self) -> None:
        """Warm start for the next cycle: drop the executed step, append a zero action."""
        self.mean = torch.cat([self.mean[:, 1:], torch.zeros_like(self.mean[:, :1])], dim=1)

    def _fresh_bank(self) -> torch.Tensor:
        """A new (d, N, H) bank like :func:`smooth_noise_bank`'s (particles 0 and 1 zero)."""
        c = self.config
        knots = torch.randn(self.rollout.d_action, c.particles, c.noise_knots,
                            generator=self._generator, dtype=self.dtype, device=self.device)
        bank = knots @ self._knots_to_horizon
        bank = bank / bank.std(dim=(1, 2), keepdim=True, correction=0)
        bank[:, :2] = 0.0
        return bank

    def sample(self) -> torch.Tensor:
        """(d, N, H) action particles around the current mean."""
        if self.config.resample_noise:
            self._bank = self._fresh_bank()
        actions = self.mean[:, None, :] + self.std.view(-1, 1, 1) * self._bank
        return (actions * self._zero_mask).clamp(-self.action_bound, self.action_bound)

    def optimize(self) -> torch.Tensor:
        """Run ``iterations`` MPPI updates; returns the (N,) costs of the last batch."""
        c = self.config
        for _ in range(c.iterations):
            actions = self.sample()
            cost = self.rollout.cost(actions)
            best = cost.min()
            scale = (cost.median() - best).clamp(min=1e-6)
            weights = torch.softmax(-(cost - best) / (c.temperature * scale), dim=0)
            new_mean = (actions * weights.view(1, -1, 1)).sum(1)
            self.mean = (1 - c.step_size_mean) * self.mean + c.step_size_mean * new_mean
            variance = ((actions - new_mean[:, None, :]).square() * weights.view(1, -1, 1)
                        ).sum(1).mean(1)
            std = torch.sqrt((1 - c.step_size_cov) * self.std.square()
                             + c.step_size_cov * variance)
            self.std = std.clamp(c.min_std_rad_s2, c.max_std_rad_s2)
        return cost
