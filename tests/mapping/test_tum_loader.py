"""Recorded input of ``telekit map``: TUM associations, depth scale and the pose convention."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mapping_scenes import Box, Plane, Scene, look_at, render

from telekit.errors import UserError
from telekit.geometry.camera import PinholeIntrinsics, deproject_pixels, project_points
from telekit.geometry.transforms import invert_transform, transform_points
from telekit.io.recording import CameraRecordingWriter, load_recording
from telekit.mapping.offline import map_recording

INTRINSICS = PinholeIntrinsics.from_fov(160, 120, 60.0)
KNOWN_POINT_WORLD_M = np.array([0.9, 0.1, 0.0])  # on the floor
LEFT_BOX = Box((0.9, 0.35, 0.1), (0.05, 0.05, 0.1))  # to the camera's left (+y, looking along +x)


def _write(folder, poses, depth_scale=5000.0, stamps=None):
    with Scene((Plane(0.0), LEFT_BOX)) as scene, \
            CameraRecordingWriter(folder, INTRINSICS, depth_scale=depth_scale) as writer:
        for i, pose in enumerate(poses):
            rgb, depth, _ = render(scene, INTRINSICS, pose)
            writer.add(stamps[i] if stamps else 0.1 * i, rgb, depth, pose)


def _poses(count=4):
    return [look_at((0.2 + 0.02 * i, 0.0, 0.8), KNOWN_POINT_WORLD_M) for i in range(count)]


def test_pose_convention_against_a_known_point(tmp_path):
    _write(tmp_path / "cam", _poses(1))
    recording = load_recording(tmp_path / "cam")["cam"]
    frame = recording.frames[0]
    _, depth = recording.read(0)
    uv = project_points(recording.intrinsics,
                        transform_points(invert_transform(frame.world_T_camera),
                                         KNOWN_POINT_WORLD_M))
    u, v = np.round(uv).astype(int)
    point = transform_points(frame.world_T_camera,
                             deproject_pixels(recording.intrinsics, np.array([u, v]), depth[v, u]))
    assert np.linalg.norm(point - KNOWN_POINT_WORLD_M) < 0.02
    # optical frame: z forward (towards the point), y down (the top rows see farther), x right
    rotation = frame.world_T_camera[:3, :3]
    assert rotation[:, 2] @ (KNOWN_POINT_WORLD_M - frame.world_T_camera[:3, 3]) > 0
    assert rotation[2, 1] < 0
    assert depth[0].mean() > depth[-1].mean()
    box_pixels = project_points(recording.intrinsics, transform_points(
        invert_transform(frame.world_T_camera), np.array(LEFT_BOX.centre_m)))
    assert box_pixels[0] < INTRINSICS.cx


def test_quaternion_order_is_xyzw(tmp_path):
    _write(tmp_path / "cam", _poses(1))
    gt = tmp_path / "cam" / "groundtruth.txt"
    stamp = gt.read_text().splitlines()[-1].split()[0]
    s = np.sqrt(0.5)
    gt.write_text(f"{stamp} 1 2 3 0 0 {s} {s}\n")  # 90° about world z
    frame = load_recording(tmp_path / "cam")["cam"].frames[0]
    np.testing.assert_allclose(frame.world_T_camera[:3, :3],
                               [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-9)
    np.testing.assert_allclose(frame.world_T_camera[:3, 3], [1, 2, 3])


def test_association_with_offsets_and_tolerance(tmp_path):
    folder = tmp_path / "cam"
    _write(folder, _poses(4))
    depth_list = folder / "depth.txt"
    lines = []
    for line in depth_list.read_text().splitlines():
        if line.startswith("#"):
            lines.append(line)
            continue
        stamp, path = line.split()
        lines.append(f"{float(stamp) + 0.012:.6f} {path}")  # depth 12 ms after rgb
    depth_list.write_text("\n".join(lines) + "\n")
    result = map_recording(folder, tolerance_s=0.02)
    assert result.frames_used == {"cam": 4} and not result.warnings
    with pytest.raises(UserError, match="within 0.005 s"):
        map_recording(folder, tolerance_s=0.005)


def test_depth_scale_from_camera_json_and_flag(tmp_path):
    folder = tmp_path / "cam"
    _write(folder, _poses(2), depth_scale=1000.0)
    assert json.loads((folder / "camera.json").read_text())["depth_scale"] == 1000.0
    recording = load_recording(folder)["cam"]
    _, depth = recording.read(0)
    with Scene((Plane(0.0), LEFT_BOX)) as scene:
        _, rendered, _ = render(scene, INTRINSICS, recording.frames[0].world_T_camera)
    np.testing.assert_allclose(depth, rendered, atol=0.5e-3 + 1e-6)
    right = map_recording(folder)
    point = KNOWN_POINT_WORLD_M[None] + [0.0, 0.0, 0.1]  # 10 cm above the floor
    assert abs(right.grid.query(point)[0] - 0.1) < 0.05
    wrong = map_recording(folder, depth_scale=5000.0)  # depths 5x too short: floor floats
    assert abs(wrong.grid.query(point)[0] - 0.1) > 0.1


def test_intrinsics_flag_replaces_camera_json(tmp_path):
    folder = tmp_path / "cam"
    _write(folder, _poses(2))
    (folder / "camera.json").unlink()
    k = INTRINSICS
    flag = map_recording(folder, intrinsics=(k.fx, k.fy, k.cx, k.cy), depth_scale=5000.0)
    assert flag.frames_used == {"cam": 2}
    point = KNOWN_POINT_WORLD_M[None] + [0.0, 0.0, 0.1]
    assert abs(flag.grid.query(point)[0] - 0.1) < 0.05
