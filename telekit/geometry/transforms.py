"""Homogeneous transforms and the one quaternion adapter of the codebase.

Quaternions are ``[x, y, z, w]`` everywhere (the order of scipy, pybullet and TUM files).
Poses are 4×4 matrices named ``a_T_b``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "make_transform",
    "invert_transform",
    "transform_points",
    "quat_xyzw_to_matrix",
    "matrix_to_quat_xyzw",
    "rpy_to_matrix",
    "pose_to_transform",
    "transform_to_pose",
]


def make_transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Build a 4×4 transform from a 3×3 rotation and a 3-vector translation."""
    a_T_b = np.eye(4)
    a_T_b[:3, :3] = rotation
    a_T_b[:3, 3] = translation
    return a_T_b


def invert_transform(a_T_b: np.ndarray) -> np.ndarray:
    """Return ``b_T_a`` for a rigid ``a_T_b``."""
    rotation = a_T_b[:3, :3]
    return make_transform(rotation.T, -rotation.T @ a_T_b[:3, 3])


def transform_points(a_T_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """Map (..., 3) points from frame b to frame a."""
    points_b = np.asarray(points_b, dtype=float)
    return points_b @ a_T_b[:3, :3].T + a_T_b[:3, 3]


def quat_xyzw_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix()


def matrix_to_quat_xyzw(rotation: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(np.asarray(rotation, dtype=float)).as_quat()


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes x, y, z) to a rotation matrix."""
    return Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix()


def pose_to_transform(position: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    return make_transform(quat_xyzw_to_matrix(quat_xyzw), np.asarray(position, dtype=float))


def transform_to_pose(a_T_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (position, quat_xyzw) of a 4×4 transform."""
    return a_T_b[:3, 3].copy(), matrix_to_quat_xyzw(a_T_b[:3, :3])
