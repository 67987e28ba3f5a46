"""Self-filtering: the robot's own pixels in a depth image, from its collision spheres.

A camera on the arm sees the gripper, the body cameras see the arm; fused into the static map,
the robot would become its own obstacle. A pixel belongs to the robot when its back-projected
point (paper: p = [(u − c_x) d / f_x, (v − c_y) d / f_y, d]) lies inside one of the robot's
collision spheres grown by ``margin_m``. The result goes to ``Mapper.integrate(exclude=...)``.
"""

from __future__ import annotations

import numpy as np

from telekit.geometry.camera import PinholeIntrinsics
from telekit.geometry.transforms import invert_transform, transform_points

__all__ = ["self_filter_mask"]


def self_filter_mask(depth_m: np.ndarray, intrinsics: PinholeIntrinsics,
                     world_T_camera: np.ndarray, sphere_centres_world_m: np.ndarray,
                     sphere_radii_m: np.ndarray, margin_m: float = 0.03) -> np.ndarray:
    """(H, W) bool: pixels whose depth point lies within ``radius + margin_m`` of a sphere.

    Args:
        depth_m: (H, W) metres along the optical axis, 0 = no return (never masked).
        sphere_centres_world_m: (S, 3) collision-sphere centres at capture time.
        sphere_radii_m: (S,) radii.
    """
    depth = np.asarray(depth_m, dtype=np.float32)
    centres_camera = transform_points(invert_transform(world_T_camera),
                                      np.asarray(sphere_centres_world_m, float).reshape(-1, 3))
    radii = np.asarray(sphere_radii_m, float).reshape(-1) + margin_m
    u = (np.arange(intrinsics.width, dtype=np.float32) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float32) - intrinsics.cy) / intrinsics.fy
    x, y = u[None, :] * depth, v[:, None] * depth
    mask = np.zeros(depth.shape, dtype=bool)
    for (cx, cy, cz), radius in zip(centres_camera, radii, strict=True):
        if cz + radius <= 0:
            continue  # behind the camera
        mask |= (x - cx) ** 2 + (y - cy) ** 2 + (depth - cz) ** 2 <= radius * radius
    return mask & (depth > 0)
