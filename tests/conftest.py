"""Shared fixtures. Every random source in the tests is seeded."""

from __future__ import annotations

import random

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _seed_everything():
    random.seed(0)
    np.random.seed(0)
    try:
        import torch

        torch.manual_seed(0)
    except ImportError:
        pass


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture
def valve_robot():
    from telekit.sim.sim_robot import SimRobot

    with SimRobot("valve") as robot:
        yield robot
