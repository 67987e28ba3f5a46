"""The operator's body frame {B} from 3D skeleton landmarks (eqs. centroids, vertical_axis,
body_frame).

Axes of {B} (camera-derived, right-handed):
    x̂ = operator's right (shoulder span, left → right shoulder),
    ẑ = −(x̂ × û)/‖x̂ × û‖ = operator's forward (out of the chest),
    ŷ = ẑ × x̂ = operator's down.
The paper writes ŷ = x̂ × ẑ, which is the same line with the opposite sign and makes
[x̂ ŷ ẑ] left-handed (det −1); we use ẑ × x̂ so that R_B is a rotation. The fixed map from {B}
to the robot's body axes is in :mod:`telekit.operator.command`.
"""

# Frozen config dataclasses are immutable, so their instances are safe defaults.
# ruff: noqa: B008

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telekit.operator.config import BodyFrameConfig
from telekit.operator.landmarks import POSE

__all__ = [
    "BodyFrame",
    "centroid",
    "vertical_axis",
    "body_axes",
    "body_origin",
    "estimate_body_frame",
    "orthonormalize_axes",
]


@dataclass(frozen=True)
class BodyFrame:
    """{B} in the camera's optical frame.

    Attributes:
        origin_camera_m: (3,) o_B.
        camera_R_body: (3, 3) R_B = [x̂ ŷ ẑ] (columns), a rotation.
        vertical_source: which case of eq. (vertical_axis): "ankles", "hips" or "camera".
    """

    origin_camera_m: np.ndarray
    camera_R_body: np.ndarray
    vertical_source: str


def centroid(p_right: np.ndarray, p_left: np.ndarray) -> np.ndarray:
    """Eq. (centroids): c_i = (p_iR + p_iL) / 2."""
    return (np.asarray(p_right, dtype=float) + np.asarray(p_left, dtype=float)) / 2.0


def _unit(v: np.ndarray) -> np.ndarray | None:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-9 and np.isfinite(norm) else None


def vertical_axis(c_shoulders: np.ndarray, c_hips: np.ndarray | None,
                  c_ankles: np.ndarray | None, camera_up: np.ndarray
                  ) -> tuple[np.ndarray, str]:
    """Eq. (vertical_axis): û from ankles if visible, else hips, else the camera's up.

    ``c_hips``/``c_ankles`` are None when that pair is not visible. Returns (û, source).
    """
    for c_low, source in ((c_ankles, "ankles"), (c_hips, "hips")):
        if c_low is not None:
            u = _unit(c_shoulders - c_low)
            if u is not None:
                return u, source
    return _unit(np.asarray(camera_up, dtype=float)), "camera"


def body_axes(p_sh_right: np.ndarray, p_sh_left: np.ndarray, u_hat: np.ndarray
              ) -> np.ndarray | None:
    """Eq. (body_frame): R_B = [x̂ ŷ ẑ] with x̂ along the shoulders, ẑ = −x̂×û/‖x̂×û‖, ŷ = ẑ×x̂.

    Returns None when the shoulders coincide or lie along û (no frame can be built).
    """
    x = _unit(np.asarray(p_sh_right, dtype=float) - np.asarray(p_sh_left, dtype=float))
    if x is None:
        return None
    cross = np.cross(x, u_hat)
    if np.linalg.norm(cross) < 0.2:  # shoulder line within ~11.5° of vertical
        return None
    z = -cross / np.linalg.norm(cross)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def body_origin(p_sh_right: np.ndarray, c_torso: np.ndarray, camera_R_body: np.ndarray
                ) -> np.ndarray:
    """o_B: the torso centroid shifted to the right-shoulder projection.

    The right shoulder projected onto the frontal plane (⊥ ẑ) through the torso centroid: the
    lateral and vertical position of the right shoulder (the operator's "arm base", like the
    robot's shoulder) with the depth of the torso centroid, which averages more landmarks.
    """
    z = camera_R_body[:, 2]
    offset = np.asarray(p_sh_right, dtype=float) - c_torso
    return c_torso + offset - float(offset @ z) * z


def orthonormalize_axes(x_axis: np.ndarray, z_axis: np.ndarray) -> np.ndarray:
    """Rebuild a rotation [x̂ ŷ ẑ] from (smoothed) x and z directions, keeping x exact."""
    x = x_axis / np.linalg.norm(x_axis)
    z = z_axis - float(z_axis @ x) * x
    z = z / np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def _pair(points: np.ndarray, visibility: np.ndarray, right: int, left: int,
          threshold: float) -> tuple[np.ndarray, np.ndarray] | None:
    ok = all(visibility[i] >= threshold and np.all(np.isfinite(points[i])) for i in (right, left))
    return (points[right], points[left]) if ok else None


def estimate_body_frame(points_camera_m: np.ndarray, visibility: np.ndarray,
                        config: BodyFrameConfig = BodyFrameConfig()) -> BodyFrame | None:
    """{B} from the 33 deprojected pose landmarks (NaN rows = missing); None if not possible.

    Needs both shoulders visible with depth; hips and ankles count only when both of a pair
    are visible (≥ their threshold) and have depth.
    """
    shoulders = _pair(points_camera_m, visibility, POSE.R_SHOULDER, POSE.L_SHOULDER,
                      config.shoulder_visibility_min)
    if shoulders is None:
        return None
    hips = _pair(points_camera_m, visibility, POSE.R_HIP, POSE.L_HIP, config.hip_visibility_min)
    ankles = _pair(points_camera_m, visibility, POSE.R_ANKLE, POSE.L_ANKLE,
                   config.ankle_visibility_min)
    c_sh = centroid(*shoulders)
    c_hp = centroid(*hips) if hips is not None else None
    c_ak = centroid(*ankles) if ankles is not None else None
    u_hat, source = vertical_axis(c_sh, c_hp, c_ak, np.asarray(config.camera_up))
    camera_R_body = body_axes(shoulders[0], shoulders[1], u_hat)
    if camera_R_body is None:
        return None
    c_torso = c_sh if c_hp is None else (c_sh + c_hp) / 2.0
    origin = body_origin(shoulders[0], c_torso, camera_R_body)
    return BodyFrame(origin_camera_m=origin, camera_R_body=camera_R_body,
                     vertical_source=source)
