"""Signed Euclidean distance field from a TSDF layer (exact EDT, scipy.ndimage).

A voxel is *occupied* when it was observed on or behind a surface (TSDF ≤ 0), or, by policy,
when it was never observed. With occupancy O, the ESDF at voxel centre x is

    d(x) = +(EDT_O(x) − h)    if x ∉ O   (metres to the nearest occupied centre, minus h)
    d(x) = −(EDT_free(x) − h) if x ∈ O

with h = half a voxel, so the zero level lies half-way between an occupied voxel and its free
neighbour (error below one voxel for any surface, as the tests check).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["AlignedBox", "occupancy_from_tsdf", "signed_distance_from_occupancy"]

_FACE_NEIGHBOURS = ndimage.generate_binary_structure(3, 1)


@dataclass(frozen=True)
class AlignedBox:
    """Axis-aligned box in world coordinates (metres)."""

    min_world_m: tuple[float, float, float]
    max_world_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "min_world_m", tuple(float(v) for v in self.min_world_m))
        object.__setattr__(self, "max_world_m", tuple(float(v) for v in self.max_world_m))

    def union(self, other: AlignedBox) -> AlignedBox:
        return AlignedBox(np.minimum(self.min_world_m, other.min_world_m),
                          np.maximum(self.max_world_m, other.max_world_m))

    def corners(self) -> np.ndarray:
        """(8, 3) corner points in world."""
        lo, hi = self.min_world_m, self.max_world_m
        return np.array([(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                         for z in (lo[2], hi[2])])

    def contains(self, points_world_m: np.ndarray) -> np.ndarray:
        """(...) bool: which of the (..., 3) points lie inside (faces included)."""
        p = np.asarray(points_world_m, dtype=float)
        return np.all((p >= self.min_world_m) & (p <= self.max_world_m), axis=-1)

    def voxel_slices(self, origin_world_m, voxel_size_m: float, shape) -> tuple[slice, ...]:
        """Index slices of the voxels whose centres lie inside the box (may be empty)."""
        origin = np.asarray(origin_world_m, dtype=float)
        lo = np.ceil((np.asarray(self.min_world_m) - origin) / voxel_size_m - 1e-9).astype(int)
        hi = np.floor((np.asarray(self.max_world_m) - origin) / voxel_size_m + 1e-9).astype(int)
        lo = np.clip(lo, 0, np.asarray(shape))
        hi = np.clip(hi + 1, 0, np.asarray(shape))
        return tuple(slice(int(a), int(max(a, b))) for a, b in zip(lo, hi, strict=True))


def occupancy_from_tsdf(tsdf_m: np.ndarray, weight: np.ndarray, unknown_is_obstacle: bool,
                        fill_enclosed_unknown: bool = True) -> np.ndarray:
    """(X, Y, Z) bool occupancy of a TSDF layer.

    Observed voxels are occupied where TSDF ≤ 0. Unobserved voxels are occupied under the
    "obstacle" policy; under "free" only those in pockets that touch no observed free voxel
    (object interiors deeper than the truncation band) when ``fill_enclosed_unknown``.
    """
    observed = weight > 0
    occupied = observed & (tsdf_m <= 0)
    unknown = ~observed
    if unknown_is_obstacle:
        return occupied | unknown
    if fill_enclosed_unknown and unknown.any():
        labels, count = ndimage.label(unknown, structure=_FACE_NEIGHBOURS)
        free_observed = observed & ~occupied
        near_free = ndimage.binary_dilation(free_observed, structure=_FACE_NEIGHBOURS)
        open_labels = np.unique(labels[near_free & unknown])
        enclosed = np.ones(count + 1, dtype=bool)
        enclosed[0] = False
        enclosed[open_labels] = False
        occupied |= enclosed[labels]
    return occupied


def signed_distance_from_occupancy(occupied: np.ndarray, voxel_size_m: float) -> np.ndarray:
    """(X, Y, Z) float32 signed distance in metres, positive in free space (equation above).

    With nothing occupied the field is the grid diagonal everywhere (and its negative when
    everything is occupied), so a query never reads an undefined value.
    """
    half = 0.5 * voxel_size_m
    if not occupied.any() or occupied.all():
        diagonal = float(np.linalg.norm(occupied.shape)) * voxel_size_m
        return np.full(occupied.shape, -diagonal if occupied.any() else diagonal, np.float32)
    outside = ndimage.distance_transform_edt(~occupied, sampling=voxel_size_m)
    inside = ndimage.distance_transform_edt(occupied, sampling=voxel_size_m)
    return np.where(occupied, half - inside, outside - half).astype(np.float32)
