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
        self._rows = torch.as_tensor(rows, dtype=dtype, device=self.device)
        self._scale = torch.as_tensor(scale[[2, 1, 0]], dtype=dtype, device=self.device)
        self._eye = torch.eye(3, dtype=dtype, device=self.device)
        self._zero = torch.zeros(3, dtype=dtype, device=self.device)
        self._offset = torch.as_tensor(offset, dtype=dtype, device=self.device)
        self._limit = torch.as_tensor(limit, dtype=dtype, device=self.device)

    def distance(self, points_world_m: torch.Tensor) -> torch.Tensor:
        """Signed distance at (3, M) world points; returns (M,)."""
        return self.distance_body(points_world_m[None], self._eye, self._zero)[0]

    def distance_body(self, points_body_m: torch.Tensor, world_R_body: torch.Tensor,
                      p_body_world_m: torch.Tensor) -> torch.Tensor:
        """Signed distance at (S, 3, M) points given in a frame posed at (R, p) in the world;
        returns (S, M)."""
        value, inside = self._sample(points_body_m, world_R_body, p_body_world_m, None)
        return torch.where(inside, value, torch.full_like(value, self.grid.outside_m))

    def lower_bound_body(self, centres_body_m: torch.Tensor, radii_m: torch.Tensor,
                         world_R_body: torch.Tensor, p_body_world_m: torch.Tensor
                         ) -> torch.Tensor:
        """Lower bound (S, M) of the distance anywhere within ``radii_m`` (S,) of the centres.

        Trilinear interpolation of a 1-Lipschitz distance has per-axis slopes ≤ 1, hence is
        √3-Lipschitz: d(x) ≥ d(c) − √3 r. Balls that leave the grid get −inf (the field jumps
        to ``outside_m`` there, so no bound holds).
        """
        value, inside = self._sample(centres_body_m, world_R_body, p_body_world_m, radii_m)
        bound = value - 3 ** 0.5 * radii_m.view(-1, 1)
        return torch.where(inside, bound, torch.full_like(bound, -torch.inf))

    def _sample(self, points: torch.Tensor, world_R_body: torch.Tensor,
                p_body_world_m: torch.Tensor, margin_m: torch.Tensor | None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        # u = A (R x + p) + b, one row per grid_sample coordinate, on contiguous (S, M) planes
        a = self._rows @ world_R_body
        b = self._rows @ p_body_world_m + self._offset
        x, y, z = points.unbind(1)
        planes = [a[k, 0] * x + a[k, 1] * y + a[k, 2] * z + b[k] for k in range(3)]
        limits = [self._limit[k] if margin_m is None else
                  (self._limit[k] - margin_m * self._scale[k]).view(-1, 1) for k in range(3)]
        inside = (planes[0].abs() <= limits[0]) & (planes[1].abs() <= limits[1]) \
            & (planes[2].abs() <= limits[2])
        u = torch.stack(planes, dim=-1)
        value = F.grid_sample(self._volume, u.view(1, 1, 1, -1, 3), mode="bilinear",
                              padding_mode="border", align_corners=True).view(inside.shape)
        return value, inside
