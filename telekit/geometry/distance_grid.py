"""Immutable signed-distance snapshots on a dense voxel grid.

The one structure that passes distance fields between stages: the simulator's ground truth
(`telekit.sim.distance_field`), the live ESDF of `telekit.mapping`, and the controller's
collision cost. A new map is a new object (with a higher ``version``) swapped in atomically;
nothing mutates a published snapshot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DistanceGrid"]


@dataclass(frozen=True)
class DistanceGrid:
    """Signed distance in metres (positive in free space) sampled at voxel centres.

    Attributes:
        sdf_m: (X, Y, Z) float32, axis order x, y, z.
        origin_world_m: world position of the centre of voxel [0, 0, 0].
        voxel_size_m: edge length of a voxel.
        version: increases with every published snapshot.
        stamp_s: time of the newest data the snapshot contains (simulated or wall clock).
        outside_m: distance reported for queries outside the grid (outside = free).
    """

    sdf_m: np.ndarray
    origin_world_m: np.ndarray
    voxel_size_m: float
    version: int = 0
    stamp_s: float = 0.0
    outside_m: float = 1.0

    def __post_init__(self) -> None:
        sdf = np.ascontiguousarray(self.sdf_m, dtype=np.float32)
        sdf.setflags(write=False)
        origin = np.asarray(self.origin_world_m, dtype=float).reshape(3).copy()
        origin.setflags(write=False)
        object.__setattr__(self, "sdf_m", sdf)
        object.__setattr__(self, "origin_world_m", origin)
        if sdf.ndim != 3:
            raise ValueError(f"sdf_m must be (X, Y, Z), got shape {sdf.shape}")
        if not self.voxel_size_m > 0:
            raise ValueError(f"voxel_size_m must be positive, got {self.voxel_size_m}")

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.sdf_m.shape  # type: ignore[return-value]

    @property
    def upper_world_m(self) -> np.ndarray:
        """World position of the centre of the last voxel."""
        return self.origin_world_m + (np.array(self.shape) - 1) * self.voxel_size_m

    def voxel_centres(self) -> np.ndarray:
        """(X, Y, Z, 3) world positions of all voxel centres."""
        axes = [self.origin_world_m[i] + np.arange(n) * self.voxel_size_m
                for i, n in enumerate(self.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def query(self, points_world_m: np.ndarray) -> np.ndarray:
        """Trilinear signed distance at (..., 3) world points; ``outside_m`` off the grid."""
        points = np.asarray(points_world_m, dtype=float)
        flat = points.reshape(-1, 3)
        g = (flat - self.origin_world_m) / self.voxel_size_m
        upper = np.array(self.shape) - 1
        inside = np.all((g >= 0) & (g <= upper), axis=1)
        g = np.clip(g, 0, upper)
        i0 = np.minimum(np.floor(g).astype(int), np.maximum(upper - 1, 0))
        t = g - i0
        i1 = np.minimum(i0 + 1, upper)
        out = np.zeros(len(flat))
        for dx in (0, 1):
            wx = t[:, 0] if dx else 1 - t[:, 0]
            ix = i1[:, 0] if dx else i0[:, 0]
            for dy in (0, 1):
                wy = t[:, 1] if dy else 1 - t[:, 1]
                iy = i1[:, 1] if dy else i0[:, 1]
                for dz in (0, 1):
                    wz = t[:, 2] if dz else 1 - t[:, 2]
                    iz = i1[:, 2] if dz else i0[:, 2]
                    out += wx * wy * wz * self.sdf_m[ix, iy, iz]
        out[~inside] = self.outside_m
        return out.reshape(points.shape[:-1])

    def save_npz(self, path: str) -> None:
        np.savez_compressed(path, esdf=self.sdf_m, origin=self.origin_world_m,
                            voxel_size=np.float64(self.voxel_size_m),
                            version=np.int64(self.version), stamp_s=np.float64(self.stamp_s))

    @classmethod
    def load_npz(cls, path: str) -> DistanceGrid:
        with np.load(path) as data:
            return cls(sdf_m=data["esdf"], origin_world_m=data["origin"],
                       voxel_size_m=float(data["voxel_size"]),
                       version=int(data["version"]) if "version" in data else 0,
                       stamp_s=float(data["stamp_s"]) if "stamp_s" in data else 0.0)
