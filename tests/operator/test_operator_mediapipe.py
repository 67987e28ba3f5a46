"""Real MediaPipe (the models inside the mediapipe 0.10.14 wheel) on real photographs."""

import numpy as np
import pytest

from telekit.geometry.camera import PinholeIntrinsics
from telekit.operator.frames import OperatorFrame
from telekit.operator.tracker import OperatorTracker

data = pytest.importorskip("skimage.data")


def _run(rgb, frames=8, depth_m=1.5):
    height, width = rgb.shape[:2]
    intrinsics = PinholeIntrinsics.from_fov(width, height, 60.0)
    depth = np.full((height, width), depth_m, np.float32)
    tracker = OperatorTracker()
    results = [tracker.step(OperatorFrame(i / 30.0, rgb, depth, intrinsics))
               for i in range(frames)]
    tracker.close()
    return results


def test_astronaut_upper_body_photo():
    """The astronaut photo ends at the hips (MediaPipe's hip visibility < 0.5): camera up."""
    results = _run(data.astronaut())
    last = results[-1]
    assert last.status == "ok"
    assert last.vertical_axis == "camera"
    assert last.p_target_body_m is not None and np.all(np.isfinite(last.p_target_body_m))
    # the right wrist hangs below the right shoulder in the photo: the robot hand goes down
    assert last.p_target_body_m[2] < 0.188 - 0.3
    # x̂ lies along the shoulder line, pointing to the operator's right (image left)
    uv = last.landmarks.pose_uv_px
    shoulder_line = uv[12] - uv[11]
    x_axis = last.body_frame.camera_R_body[:, 0]
    image_direction = x_axis[:2] / np.linalg.norm(x_axis[:2])
    assert image_direction @ (shoulder_line / np.linalg.norm(shoulder_line)) > 0.99
    assert x_axis[0] < -0.9
    r = last.body_frame.camera_R_body
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-9)
    assert np.linalg.det(r) == pytest.approx(1.0)


@pytest.mark.parametrize("image", ["coffee", "blank"])
def test_no_person(image):
    rgb = data.coffee() if image == "coffee" else np.full((480, 640, 3), 128, np.uint8)
    results = _run(rgb, frames=3)
    assert [r.status for r in results] == ["no_person"] * 3
    assert results[-1].p_target_body_m is None and results[-1].gesture == "none"
