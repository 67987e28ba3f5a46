"""Intrinsics, camera poses, rendered depth and segmentation agree (≤ 1 px, ≤ 1 cm)."""

from dataclasses import replace

import numpy as np
import pytest

from telekit.geometry.camera import deproject_pixels, project_points
from telekit.geometry.primitives import Primitive
from telekit.geometry.transforms import invert_transform, make_transform, transform_points
from telekit.robot.interface import CAMERA_NAMES
from telekit.sim.scene import ObjectSpec, ShapeSpec, load_scene
from telekit.sim.sim_robot import SimRobot

pytestmark = pytest.mark.sim

BOX_SIZE = (0.06, 0.08, 0.05)


def marker_scene(camera: str, offset_camera_m=(0.04, -0.03, 0.45)):
    """The valve scene's floor plus one box placed in front of ``camera`` at the ready pose."""
    base = load_scene("valve")
    with SimRobot(replace(base, objects=(base.object("floor"),))) as probe:
        world_T_camera = probe.world_T_link(probe.model.cameras[camera].link)
    centre = transform_points(world_T_camera, np.array(offset_camera_m))
    box = ObjectSpec(name="marker", description="test box", role="target",
                     position_m=tuple(centre), shapes=(ShapeSpec("box", BOX_SIZE),))
    return replace(base, objects=(base.object("floor"), box)), centre


@pytest.mark.parametrize("camera", CAMERA_NAMES)
def test_projection_depth_and_segmentation_agree(camera):
    spec, centre = marker_scene(camera)
    with SimRobot(spec) as robot:
        frame = robot.capture(camera)
        marker_id = robot.scene_body("marker").info.object_id
    mask = frame.segmentation == marker_id
    assert mask.sum() > 50
    camera_T_world = invert_transform(frame.world_T_camera)
    # silhouette: the projected corners bound the mask to within one pixel
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    corners = centre + signs * np.array(BOX_SIZE) / 2
    uv = project_points(frame.intrinsics, transform_points(camera_T_world, corners))
    rows, cols = np.nonzero(mask)
    assert cols.min() == pytest.approx(uv[:, 0].min(), abs=1.0)
    assert cols.max() == pytest.approx(uv[:, 0].max(), abs=1.0)
    assert rows.min() == pytest.approx(uv[:, 1].min(), abs=1.0)
    assert rows.max() == pytest.approx(uv[:, 1].max(), abs=1.0)
    # every masked pixel deprojects, with its rendered depth, onto the box surface
    pixels = np.stack([cols, rows], axis=1).astype(float)
    points_world = transform_points(frame.world_T_camera,
                                    deproject_pixels(frame.intrinsics, pixels, frame.depth_m[mask]))
    box = Primitive("box", BOX_SIZE, make_transform(np.eye(3), centre))
    assert np.abs(box.sdf(points_world)).max() <= 0.01
    # the pixel of the box centre's projection shows the box
    u, v = np.round(project_points(frame.intrinsics,
                                   transform_points(camera_T_world, centre))).astype(int)
    assert frame.segmentation[v, u] == marker_id


def test_camera_frames_are_optical_and_move_with_the_arm(valve_robot):
    before = valve_robot.capture("hand").world_T_camera
    rotation = before[:3, :3]
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-6)
    # at the ready pose the hand looks forward (+x world) with image-down = world-down
    np.testing.assert_allclose(rotation[:, 2], [1, 0, 0], atol=0.02)
    np.testing.assert_allclose(rotation[:, 1], [0, 0, -1], atol=0.02)
    q = valve_robot.joint_state().position_rad
    valve_robot.reset_arm(q + np.array([0.3, 0, 0, 0, 0, 0]))
    after = valve_robot.capture("hand").world_T_camera
    assert np.linalg.norm(after[:3, 3] - before[:3, 3]) > 0.1
    body = valve_robot.capture("frontleft").world_T_camera
    np.testing.assert_allclose(body, valve_robot.world_T_link("frontleft_optical"))
