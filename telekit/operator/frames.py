"""One RGB-D frame of the operator camera, as every source delivers it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telekit.geometry.camera import PinholeIntrinsics
from telekit.operator.landmarks import Landmarks2D

__all__ = ["OperatorFrame"]


@dataclass(frozen=True)
class OperatorFrame:
    """An aligned RGB-D frame.

    Attributes:
        stamp_s: capture time (s).
        rgb: (H, W, 3) uint8.
        depth_m: (H, W) float32 metres along the optical axis, aligned with ``rgb``; 0 = none.
        intrinsics: pinhole model of ``rgb``.
        landmarks: 2D landmarks when the source provides them (the synthetic operator);
            None → the tracker runs MediaPipe on ``rgb``.
        world_T_camera: 4×4 camera pose when known (synthetic), else None.
    """

    stamp_s: float
    rgb: np.ndarray
    depth_m: np.ndarray
    intrinsics: PinholeIntrinsics
    landmarks: Landmarks2D | None = None
    world_T_camera: np.ndarray | None = None
