"""Pinhole camera model in the optical frame (x right, y down, z forward)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["PinholeIntrinsics", "project_points", "deproject_pixels", "deproject_mask"]


@dataclass(frozen=True)
class PinholeIntrinsics:
    """Intrinsics in pixels of an undistorted image of ``width`` × ``height``."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_fov(cls, width: int, height: int, vertical_fov_deg: float) -> PinholeIntrinsics:
        """Square pixels, principal point at the image centre."""
        f = 0.5 * height / np.tan(np.deg2rad(vertical_fov_deg) / 2.0)
        return cls(fx=f, fy=f, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0,
                   width=width, height=height)

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def to_dict(self) -> dict:
        return asdict(self)


def project_points(intrinsics: PinholeIntrinsics, points_camera: np.ndarray) -> np.ndarray:
    """Project (..., 3) optical-frame points to (..., 2) pixel coordinates (u, v).

    The paper's reprojection equation: u = f_x X/Z + c_x, v = f_y Y/Z + c_y.
    Points with Z ≤ 0 give NaN.
    """
    points_camera = np.asarray(points_camera, dtype=float)
    z = points_camera[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsics.fx * points_camera[..., 0] / z + intrinsics.cx
        v = intrinsics.fy * points_camera[..., 1] / z + intrinsics.cy
    uv = np.stack([u, v], axis=-1)
    uv[z <= 0] = np.nan
    return uv


def deproject_pixels(intrinsics: PinholeIntrinsics, uv: np.ndarray, depth_m: np.ndarray
                     ) -> np.ndarray:
    """Back-project pixels (..., 2) with depths (...) to optical-frame points (..., 3).

    The paper's deprojection equation: p = [(u − c_x) d / f_x, (v − c_y) d / f_y, d].
    """
    uv = np.asarray(uv, dtype=float)
    d = np.asarray(depth_m, dtype=float)
    x = (uv[..., 0] - intrinsics.cx) * d / intrinsics.fx
    y = (uv[..., 1] - intrinsics.cy) * d / intrinsics.fy
    return np.stack([x, y, d], axis=-1)


def deproject_mask(intrinsics: PinholeIntrinsics, depth_m: np.ndarray, mask: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(v, u, points (N, 3)): the pixels where ``mask`` holds and their optical-frame points."""
    v, u = np.nonzero(mask)
    depth = np.asarray(depth_m, dtype=float)
    return v, u, deproject_pixels(intrinsics, np.stack([u, v], axis=-1), depth[v, u])
