"""Eq. (deprojection): 2D landmarks + aligned depth → 3D points in the camera's optical frame."""

# Frozen config dataclasses are immutable, so their instances are safe defaults.
# ruff: noqa: B008

from __future__ import annotations

import numpy as np

from telekit.geometry.camera import PinholeIntrinsics, deproject_pixels
from telekit.operator.config import DeprojectionConfig

__all__ = ["window_median_depth", "deproject_landmarks"]


def window_median_depth(depth_m: np.ndarray, uv_px: np.ndarray,
                        config: DeprojectionConfig = DeprojectionConfig()) -> np.ndarray:
    """Median of the valid depths in each landmark's window (eq. deprojection's d).

    Args:
        depth_m: (H, W) depth in metres aligned with the RGB image; 0 and NaN are invalid.
        uv_px: (N, 2) pixel coordinates.
    Returns:
        (N,) metres, NaN where the landmark lies outside the image or its window has no
        valid depth (the landmark is then missing).
    """
    uv_px = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    height, width = depth_m.shape
    half = config.window_px // 2
    offsets = np.arange(-half, half + 1)
    centre_u = np.round(uv_px[:, 0])
    centre_v = np.round(uv_px[:, 1])
    inside = np.isfinite(centre_u) & np.isfinite(centre_v) & (centre_u >= 0) & \
        (centre_u < width) & (centre_v >= 0) & (centre_v < height)
    centre_u = np.where(inside, centre_u, 0).astype(int)
    centre_v = np.where(inside, centre_v, 0).astype(int)
    us = centre_u[:, None, None] + offsets[None, None, :]
    vs = centre_v[:, None, None] + offsets[None, :, None]
    in_image = (us >= 0) & (us < width) & (vs >= 0) & (vs < height)
    values = depth_m[np.clip(vs, 0, height - 1), np.clip(us, 0, width - 1)].astype(float)
    valid = in_image & np.isfinite(values) & (values >= config.min_depth_m) & \
        (values <= config.max_depth_m)
    values = np.where(valid, values, np.nan).reshape(len(uv_px), -1)
    result = np.full(len(uv_px), np.nan)
    has_depth = inside & valid.reshape(len(uv_px), -1).any(axis=1)
    if has_depth.any():
        result[has_depth] = np.nanmedian(values[has_depth], axis=1)
    return result


def deproject_landmarks(intrinsics: PinholeIntrinsics, depth_m: np.ndarray, uv_px: np.ndarray,
                        config: DeprojectionConfig = DeprojectionConfig()) -> np.ndarray:
    """Eq. (deprojection): p_cam = [(u − c_x) d / f_x, (v − c_y) d / f_y, d].

    Returns (N, 3) optical-frame points in metres; rows of missing landmarks are NaN.
    """
    depth = window_median_depth(depth_m, uv_px, config)
    return deproject_pixels(intrinsics, np.asarray(uv_px, dtype=float).reshape(-1, 2), depth)
