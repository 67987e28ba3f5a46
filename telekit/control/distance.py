"""Trilinear signed-distance queries on a :class:`DistanceGrid` snapshot, in torch.

Same semantics as :meth:`DistanceGrid.query`: trilinear interpolation between voxel centres,
``grid.outside_m`` (free) outside the grid. The interpolation is torch's ``grid_sample``
(``align_corners=True`` puts the normalised coordinates ±1 on the first and last voxel
centres): constant time per point, whatever the grid size, on CPU and CUDA.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from telekit.geometry.distance_grid import DistanceGrid

__all__ = ["TorchGridDistance"]


class TorchGridDistance:
    """Signed distance (metres, positive in free space) of world points, batch-last.

    Attributes:
        grid: the snapshot this was built from (``version`` and ``stamp_s`` are read from it).
    """

    def __init__(self, grid: DistanceGrid, device: str | torch.device = "cpu",
                 dtype: torch.dtype = torch.float32) -> None:
        self.grid = grid
        self.device = torch.device(device)
        self.dtype = dtype
        sdf = np.array(grid.sdf_m)
        if min(sdf.shape) < 2:  # grid_sample needs two samples per axis to interpolate
            sdf = np.pad(sdf, [(0, max(0, 2 - n)) for n in sdf.shape], mode="edge")
        self._volume = torch.as_tensor(sdf, dtype=dtype, device=self.device)[None, None]
        # normalised coordinate u = 2 i / (n - 1) - 1 of index i = (p - origin) / voxel, in
        # grid_sample's (W, H, D) = (z, y, x) order
        counts = np.array(sdf.shape, dtype=float)
        scale = 2.0 / (grid.voxel_size_m * (counts - 1))
        rows = np.zeros((3, 3))
        rows[[0, 1, 2], [2, 1, 0]] = scale[[2, 1, 0]]
        offset = -1.0 - (rows @ np.asarray(grid.origin_world_m))
        limit = 1.0 + 1e-6 * (counts[[2, 1, 0]] > 1)
        limit[counts[[2, 1, 0]] != np.array(grid.shape, dtype=float)[[2, 1, 0]]] = 1e-6 - 1.0
        self._rows_t = torch.as_tensor(rows.T, dtype=dtype, device=self.device)
        self._offset = torch.as_tensor(offset, dtype=dtype, device=self.device)
        self._limit = torch.as_tensor(limit, dtype=dtype, device=self.device)

    def distance(self, points_world_m: torch.Tensor) -> torch.Tensor:
        """Signed distance at (3, M) points; returns (M,)."""
        u = torch.addmm(self._offset, points_world_m.T, self._rows_t)  # (M, 3)
        value = F.grid_sample(self._volume, u.view(1, 1, 1, -1, 3), mode="bilinear",
                              padding_mode="border", align_corners=True).view(-1)
        inside = (u.abs() <= self._limit).all(1)
        return torch.where(inside, value, torch.full_like(value, self.grid.outside_m))
