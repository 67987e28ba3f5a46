"""Trilinear signed-distance queries on a :class:`DistanceGrid` snapshot, in torch.

Same semantics as :meth:`DistanceGrid.query`: trilinear interpolation between voxel centres,
``grid.outside_m`` (free) outside the grid. The eight corner values of every cell are packed
next to each other once per snapshot, so a query is one contiguous row gather plus seven
lerps: constant time per point, whatever the grid size.
"""

from __future__ import annotations

import numpy as np
import torch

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
        sdf = grid.sdf_m
        if min(sdf.shape) < 2:
            sdf = np.pad(sdf, [(0, max(0, 2 - n)) for n in sdf.shape], mode="edge")
        corners = [sdf[dx:dx + sdf.shape[0] - 1, dy:dy + sdf.shape[1] - 1,
                       dz:dz + sdf.shape[2] - 1]
                   for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)]
        cells = np.stack(corners, axis=-1).reshape(-1, 8)
        self._cells = torch.as_tensor(cells, dtype=dtype, device=self.device)
        self._cell_counts = [n - 1 for n in sdf.shape]
        self._strides = torch.as_tensor(
            [self._cell_counts[1] * self._cell_counts[2], self._cell_counts[2], 1],
            device=self.device).view(3, 1)
        self._origin = torch.as_tensor(np.array(grid.origin_world_m), dtype=dtype,
                                       device=self.device).view(3, 1)
        self._upper = torch.as_tensor(np.array(grid.shape) - 1, dtype=dtype,
                                      device=self.device).view(3, 1)
        self._max_cell = torch.as_tensor(self._cell_counts, device=self.device).view(3, 1) - 1

    def distance(self, points_world_m: torch.Tensor) -> torch.Tensor:
        """Signed distance at (3, M) points; returns (M,)."""
        g = (points_world_m - self._origin) / self.grid.voxel_size_m
        inside = ((g >= 0) & (g <= self._upper)).all(0)
        g = torch.minimum(torch.clamp(g, min=0), self._upper)
        cell = torch.minimum(g.floor().long(), self._max_cell)
        t = g - cell
        values = self._cells.index_select(0, (cell * self._strides).sum(0)).T
        # corners ordered (dx, dy, dz) = 000, 001, 010, 011, 100, ...: lerp z, then y, then x
        v = torch.lerp(values[0::2], values[1::2], t[2])
        v = torch.lerp(v[0::2], v[1::2], t[1])
        v = torch.lerp(v[0], v[1], t[0])
        return torch.where(inside, v, torch.full_like(v, self.grid.outside_m))
