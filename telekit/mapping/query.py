"""Batched, constant-time distance queries on a :class:`DistanceGrid`, in torch.

The controller's collision cost calls this for every collision sphere of every particle and
horizon step. Move a snapshot to the device once (``from_grid``), then query as often as needed::

    field = TorchDistanceField.from_grid(grid, device="cuda", dtype=torch.float32)
    d = field.distance(points)                     # (N,) metres, positive in free space
    d, grad = field.distance_and_gradient(points)  # (N,), (N, 3) ∂d/∂p (unit-less)

The value is the trilinear interpolation of the voxel-centre samples; the gradient is the exact
derivative of that interpolant (continuous in value, piecewise across voxel faces). Points
outside the grid's sample box read ``outside_m`` (outside = free) with a zero gradient.
``distance`` is also differentiable with autograd w.r.t. ``points``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from telekit.geometry.distance_grid import DistanceGrid

__all__ = ["TorchDistanceField"]


@dataclass(frozen=True)
class TorchDistanceField:
    """A DistanceGrid on a torch device.

    Attributes:
        sdf_m: (X, Y, Z) signed distance at voxel centres.
        origin_world_m: (3,) world position of the centre of voxel [0, 0, 0].
        voxel_size_m: voxel edge in metres.
        outside_m: value returned outside the grid.
        version: the snapshot's version (compare to know when to re-upload).
        stamp_s: the snapshot's time stamp.
    """

    sdf_m: torch.Tensor
    origin_world_m: torch.Tensor
    voxel_size_m: float
    outside_m: float
    version: int = 0
    stamp_s: float = 0.0

    def __post_init__(self) -> None:
        nx, ny, nz = self.sdf_m.shape
        device = self.sdf_m.device
        step = torch.tensor([min(nx - 1, 1) * ny * nz, min(ny - 1, 1) * nz, min(nz - 1, 1)],
                            device=device)
        bits = torch.tensor([[dx, dy, dz] for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)],
                            device=device)
        object.__setattr__(self, "_upper", torch.tensor([nx - 1, ny - 1, nz - 1], device=device,
                                                        dtype=self.sdf_m.dtype))
        object.__setattr__(self, "_corner_offsets", bits @ step)                # (8,)

    @classmethod
    def from_grid(cls, grid: DistanceGrid, device: torch.device | str = "cpu",
                  dtype: torch.dtype = torch.float32) -> TorchDistanceField:
        """Copy ``grid`` to ``device`` once; queries then run there without host transfers."""
        return cls(sdf_m=torch.from_numpy(grid.sdf_m.copy()).to(device=device, dtype=dtype),
                   origin_world_m=torch.tensor(np.asarray(grid.origin_world_m), device=device,
                                                   dtype=dtype),
                   voxel_size_m=float(grid.voxel_size_m), outside_m=float(grid.outside_m),
                   version=grid.version, stamp_s=grid.stamp_s)

    def distance(self, points_world_m: torch.Tensor) -> torch.Tensor:
        """Trilinear signed distance (...,) at (..., 3) world points."""
        corners, t, inside = self._corners(points_world_m)
        cx = corners[..., 0, :, :] * (1 - t[..., 0, None, None]) \
            + corners[..., 1, :, :] * t[..., 0, None, None]
        cxy = cx[..., 0, :] * (1 - t[..., 1, None]) + cx[..., 1, :] * t[..., 1, None]
        d = cxy[..., 0] * (1 - t[..., 2]) + cxy[..., 1] * t[..., 2]
        return torch.where(inside, d, torch.full_like(d, self.outside_m))

    def distance_and_gradient(self, points_world_m: torch.Tensor
                              ) -> tuple[torch.Tensor, torch.Tensor]:
        """Signed distance (...,) and its gradient (..., 3) w.r.t. the world points."""
        corners, t, inside = self._corners(points_world_m)
        tx, ty, tz = t[..., 0, None, None], t[..., 1, None], t[..., 2]
        cx = corners[..., 0, :, :] * (1 - tx) + corners[..., 1, :, :] * tx       # (..., 2, 2)
        dcx = corners[..., 1, :, :] - corners[..., 0, :, :]                     # ∂cx/∂tx
        cxy = cx[..., 0, :] * (1 - ty) + cx[..., 1, :] * ty                     # (..., 2)
        dcxy_dx = dcx[..., 0, :] * (1 - ty) + dcx[..., 1, :] * ty
        dcxy_dy = cx[..., 1, :] - cx[..., 0, :]
        d = cxy[..., 0] * (1 - tz) + cxy[..., 1] * tz

        def along_z(pair: torch.Tensor) -> torch.Tensor:
            return pair[..., 0] * (1 - tz) + pair[..., 1] * tz

        grad = torch.stack([along_z(dcxy_dx), along_z(dcxy_dy), cxy[..., 1] - cxy[..., 0]],
                           dim=-1) / self.voxel_size_m
        d = torch.where(inside, d, torch.full_like(d, self.outside_m))
        grad = torch.where(inside[..., None], grad, torch.zeros_like(grad))
        return d, grad

    def _corners(self, points_world_m: torch.Tensor
                 ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Corner samples (..., 2, 2, 2), fractional offsets (..., 3), inside mask (...)."""
        points = torch.as_tensor(points_world_m, device=self.sdf_m.device, dtype=self.sdf_m.dtype)
        _, ny, nz = self.sdf_m.shape
        upper = self._upper
        g = (points - self.origin_world_m) / self.voxel_size_m
        inside = ((g >= -1e-6) & (g <= upper + 1e-6)).all(dim=-1)  # round-off at the faces
        g = torch.minimum(torch.clamp(g, min=0), upper)
        i0 = torch.minimum(torch.floor(g).detach(), torch.clamp(upper - 1, min=0))
        t = g - i0
        i0 = i0.long()
        base = (i0[..., 0] * ny + i0[..., 1]) * nz + i0[..., 2]
        corners = self.sdf_m.reshape(-1)[base[..., None] + self._corner_offsets]
        return corners.reshape(*base.shape, 2, 2, 2), t, inside
