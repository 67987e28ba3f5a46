"""The torch trilinear query has DistanceGrid.query's semantics."""

from __future__ import annotations

import numpy as np
import torch

from telekit.control.distance import TorchGridDistance
from telekit.geometry.distance_grid import DistanceGrid


def test_matches_numpy_query_inside_and_outside():
    rng = np.random.default_rng(0)
    grid = DistanceGrid(sdf_m=rng.normal(size=(12, 9, 7)).astype(np.float32),
                        origin_world_m=[0.1, -0.2, 0.3], voxel_size_m=0.05, outside_m=1.5)
    points = np.concatenate([rng.uniform(0.0, 0.8, size=(4000, 3)) - [0, 0.3, -0.2],
                             grid.voxel_centres().reshape(-1, 3)[::7]])
    ours = TorchGridDistance(grid, dtype=torch.float64).distance(torch.as_tensor(points.T))
    expected = grid.query(points)
    assert (expected == 1.5).any() and (expected != 1.5).any()
    np.testing.assert_allclose(ours.numpy(), expected, atol=1e-9)


def test_out_of_grid_is_free():
    grid = DistanceGrid(sdf_m=-np.ones((3, 3, 3), np.float32), origin_world_m=[0, 0, 0],
                        voxel_size_m=0.1, outside_m=2.0)
    query = TorchGridDistance(grid).distance(torch.tensor([[0.1, 0.5, -0.01],
                                                           [0.1, 0.1, 0.1],
                                                           [0.1, 0.1, 0.1]]))
    assert query.tolist() == [-1.0, 2.0, 2.0]
