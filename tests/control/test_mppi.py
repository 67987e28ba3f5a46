"""The MPPI solver's noise bank: sampled once (default) or afresh every cycle (seeded)."""

import dataclasses

import numpy as np
import torch

from telekit.control.config import MppiConfig
from telekit.control.mppi import MPPI, smooth_noise_bank


class _QuadraticRollout:
    """Cost ‖a − target‖² summed over the horizon: the solver's mean should move to target."""

    d_action = 6

    def __init__(self, target: float) -> None:
        self.target = target

    def cost(self, actions: torch.Tensor) -> torch.Tensor:
        return (actions - self.target).square().sum((0, 2))


def _solver(resample: bool, seed: int = 0) -> MPPI:
    config = MppiConfig(particles=64, horizon=12, resample_noise=resample, seed=seed)
    return MPPI(config, _QuadraticRollout(1.0), action_bound=12.0)


def _bank(solver: MPPI) -> torch.Tensor:
    solver.sample()
    return solver._bank.clone()


def _roughness(bank: np.ndarray) -> float:
    """Mean squared second difference over the horizon (white noise: 6)."""
    return float(np.mean(np.diff(bank[:, 2:], n=2, axis=-1) ** 2))


def test_fixed_bank_is_the_same_every_cycle():
    solver = _solver(resample=False)
    first = _bank(solver)
    solver.optimize()
    assert torch.equal(first, _bank(solver))
    reference = smooth_noise_bank(6, 64, 12, 5, 0)
    reference[:, :2] = 0.0
    assert np.array_equal(first.numpy(), reference.astype(np.float32))


def test_resampled_bank_changes_every_cycle_and_is_built_like_the_fixed_one():
    solver = _solver(resample=True)
    banks = [_bank(solver) for _ in range(3)]
    assert not torch.equal(banks[0], banks[1]) and not torch.equal(banks[1], banks[2])
    fixed = _bank(_solver(resample=False)).numpy()
    for bank in banks:
        assert torch.all(bank[:, :2] == 0)  # the zero action and the mean stay noise-free
        # unit variance per joint over particles and horizon (before particles 0, 1 are zeroed)
        std = bank[:, 2:].std(dim=(1, 2))
        assert torch.allclose(std, torch.ones(6), atol=0.1)
        # as smooth in time as the fixed bank (both far from white noise)
        assert 0.5 < _roughness(bank.numpy()) / _roughness(fixed) < 2.0
        assert _roughness(bank.numpy()) < 1.0


def test_resampled_banks_are_reproducible_from_the_seed():
    a, b, c = _solver(True, seed=3), _solver(True, seed=3), _solver(True, seed=4)
    for _ in range(3):
        bank_a, bank_b, bank_c = _bank(a), _bank(b), _bank(c)
        assert torch.equal(bank_a, bank_b)
        assert not torch.equal(bank_a, bank_c)


def _settled_error(solver: MPPI) -> float:
    """Mean |plan − optimum| over iterations 100–199 of a quadratic whose optimum is 1."""
    errors = []
    for k in range(200):
        solver.optimize()
        if k >= 100:
            errors.append(float((solver.mean - 1.0).abs().mean()))
    return float(np.mean(errors))


def test_resampling_removes_the_fixed_banks_bias_at_the_covariance_floor():
    # With one fixed bank the update's fixed point solves Σ w_i ε_i = 0 over the same
    # perturbations ε_i every cycle, which is not the optimum; fresh banks average that out.
    for seed in (0, 1):
        fixed, fresh = _settled_error(_solver(False, seed)), _settled_error(_solver(True, seed))
        assert fresh < 0.1, (seed, fresh)
        assert fresh < fixed / 3, (seed, fixed, fresh)


def test_config_field_reads_from_yaml_dict():
    from telekit.control.config import ControllerConfig

    config = ControllerConfig.from_dict({"mppi": {"resample_noise": True}}, where="test")
    assert config.mppi.resample_noise is True
    assert dataclasses.replace(config.mppi, resample_noise=False).resample_noise is False
