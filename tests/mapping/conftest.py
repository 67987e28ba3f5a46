"""Fixtures of the mapping tests: pybullet-rendered analytic scenes fused into a Mapper."""

from __future__ import annotations

import numpy as np
import pytest

from telekit.geometry.camera import PinholeIntrinsics
from telekit.mapping.config import MapperConfig
from telekit.mapping.mapper import Mapper
from telekit.robot.interface import CameraFrame

INTRINSICS = PinholeIntrinsics.from_fov(320, 240, 60.0)


def render_frames(scene, poses, intrinsics=INTRINSICS):
    """CameraFrames (with per-shape segmentation) of ``scene`` seen from ``poses``."""
    from mapping_scenes import render

    frames = []
    for i, pose in enumerate(poses):
        rgb, depth, seg = render(scene, intrinsics, pose)
        frames.append(CameraFrame(camera=f"cam{i}", stamp_s=0.1 * i, rgb=rgb, depth_m=depth,
                                  segmentation=seg, intrinsics=intrinsics, world_T_camera=pose))
    return frames


def fuse(frames, config=None, masks=None, device="cpu"):
    mapper = Mapper(config or MapperConfig(), device=device)
    mapper.integrate(frames, masks)
    return mapper


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(0)
