"""Live sources with stand-in camera modules: the code paths a RealSense or ZED user runs."""

import sys
import types

import numpy as np
import pytest

from telekit.errors import UserError
from telekit.operator.sources import SourceOptions, open_source, parse_source


def _fake_realsense(width=64, height=48):
    rs = types.ModuleType("pyrealsense2")

    class Frame:
        def __init__(self, data):
            self._data = data

        def get_data(self):
            return self._data

    class Frames:
        def get_color_frame(self):
            return Frame(np.full((height, width, 3), 7, np.uint8))

        def get_depth_frame(self):
            return Frame(np.full((height, width), 1500, np.uint16))

        def get_timestamp(self):
            return 1234.0

    class Profile:
        def get_device(self):
            return types.SimpleNamespace(first_depth_sensor=lambda: types.SimpleNamespace(
                get_depth_scale=lambda: 0.001))

        def get_stream(self, _):
            intr = types.SimpleNamespace(fx=50.0, fy=50.0, ppx=32.0, ppy=24.0, width=width,
                                         height=height)
            return types.SimpleNamespace(as_video_stream_profile=lambda: types.SimpleNamespace(
                get_intrinsics=lambda: intr))

    class Pipeline:
        stopped = False

        def start(self, _):
            return Profile()

        def wait_for_frames(self):
            return Frames()

        def stop(self):
            Pipeline.stopped = True

    rs.pipeline = Pipeline
    rs.config = lambda: types.SimpleNamespace(enable_stream=lambda *a: None)
    rs.align = lambda _: types.SimpleNamespace(process=lambda frames: frames)
    rs.stream = types.SimpleNamespace(color="color", depth="depth")
    rs.format = types.SimpleNamespace(rgb8="rgb8", z16="z16")
    return rs, Pipeline


def test_realsense_frames_aligned_depth_in_metres(monkeypatch):
    rs, pipeline = _fake_realsense()
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    frames = open_source("realsense")
    frame = next(frames)
    assert frame.rgb.shape == (48, 64, 3) and frame.depth_m.dtype == np.float32
    np.testing.assert_allclose(frame.depth_m, 1.5)
    assert frame.intrinsics.fx == 50.0 and frame.stamp_s == pytest.approx(1.234)
    frames.close()
    assert pipeline.stopped


def test_depth_constant_replaces_depth(monkeypatch):
    rs, _ = _fake_realsense()
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    frame = next(open_source("realsense", SourceOptions(depth_constant_m=2.0)))
    np.testing.assert_allclose(frame.depth_m, 2.0)


def test_rgb_only_camera_refused_unless_depth_constant():
    with pytest.raises(UserError, match="--depth-constant"):
        next(open_source("camera:3"))
    with pytest.raises(UserError, match="'kinect'"):
        next(open_source("camera:3", SourceOptions(depth="kinect")))


def test_parse_source():
    assert parse_source("camera:2") == ("camera", "2")
    assert parse_source("synthetic") == ("synthetic", "")
    with pytest.raises(UserError, match="camera:INDEX"):
        parse_source("/no/such/folder")


def test_multi_camera_recording_needs_one_camera(tmp_path):
    from telekit.geometry.camera import PinholeIntrinsics
    from telekit.io.recording import CameraRecordingWriter

    intr = PinholeIntrinsics.from_fov(8, 6, 60.0)
    for name in ("hand", "frontleft"):
        with CameraRecordingWriter(tmp_path / name, intr) as writer:
            writer.add(0.0, np.zeros((6, 8, 3), np.uint8), np.ones((6, 8)), np.eye(4))
    with pytest.raises(UserError, match="pass one camera folder"):
        next(open_source(str(tmp_path)))
    frame = next(open_source(str(tmp_path / "hand")))
    assert frame.rgb.shape == (6, 8, 3)


class _FakeCapture:
    """cv2.VideoCapture stand-in: 40×30 BGR frames (and a 16-bit mm depth map for OpenNI2)."""

    opened_with = None

    def __init__(self, index):
        _FakeCapture.opened_with = index
        self.released = False

    def isOpened(self):  # noqa: N802 (OpenCV's name)
        return True

    def set(self, *_):
        return True

    def get(self, _):
        return 0.0

    def grab(self):
        return True

    def retrieve(self, image=None, flag=None):
        import cv2

        if flag == cv2.CAP_OPENNI_DEPTH_MAP:
            return True, np.full((30, 40), 1200, np.uint16)
        return True, np.full((30, 40, 3), (10, 20, 30), np.uint8)

    def release(self):
        self.released = True


def test_opencv_camera_with_depth_constant_and_openni(monkeypatch):
    import cv2

    monkeypatch.setattr(cv2, "VideoCapture", _FakeCapture)
    frame = next(open_source("camera:1", SourceOptions(depth_constant_m=1.7,
                                                       horizontal_fov_deg=90.0)))
    assert _FakeCapture.opened_with == 1
    np.testing.assert_allclose(frame.depth_m, 1.7)
    assert frame.rgb[0, 0].tolist() == [30, 20, 10]  # BGR → RGB
    assert frame.intrinsics.fx == pytest.approx(20.0 / np.tan(np.deg2rad(45.0)))
    frame = next(open_source("camera:2", SourceOptions(depth="openni2")))
    assert _FakeCapture.opened_with == cv2.CAP_OPENNI2 + 2
    np.testing.assert_allclose(frame.depth_m, 1.2)


def _fake_pyzed():
    sl = types.ModuleType("pyzed.sl")
    success = "SUCCESS"

    class Mat:
        def __init__(self):
            self.data = None

        def get_data(self):
            return self.data

    class Camera:
        closed = False

        def open(self, _):
            return success

        def get_camera_information(self):
            left = types.SimpleNamespace(fx=30.0, fy=30.0, cx=20.0, cy=15.0)
            config = types.SimpleNamespace(
                calibration_parameters=types.SimpleNamespace(left_cam=left),
                resolution=types.SimpleNamespace(width=40, height=30))
            return types.SimpleNamespace(camera_configuration=config)

        def grab(self, _):
            return success

        def retrieve_image(self, mat, _):
            mat.data = np.zeros((30, 40, 4), np.uint8)
            mat.data[..., 2] = 200  # red in BGRA

        def retrieve_measure(self, mat, _):
            mat.data = np.full((30, 40), 2.5, np.float32)
            mat.data[0, 0] = np.nan

        def get_timestamp(self, _):
            return types.SimpleNamespace(get_milliseconds=lambda: 5000)

        def close(self):
            Camera.closed = True

    sl.Camera, sl.Mat = Camera, Mat
    sl.InitParameters = lambda: types.SimpleNamespace()
    sl.RuntimeParameters = lambda: None
    sl.ERROR_CODE = types.SimpleNamespace(SUCCESS=success)
    sl.UNIT = types.SimpleNamespace(METER="m")
    sl.VIEW = types.SimpleNamespace(LEFT="left")
    sl.MEASURE = types.SimpleNamespace(DEPTH="depth")
    sl.TIME_REFERENCE = types.SimpleNamespace(IMAGE="image")
    package = types.ModuleType("pyzed")
    package.sl = sl
    return package, sl, Camera


def test_zed_frames(monkeypatch):
    package, sl, camera = _fake_pyzed()
    monkeypatch.setitem(sys.modules, "pyzed", package)
    monkeypatch.setitem(sys.modules, "pyzed.sl", sl)
    frames = open_source("zed")
    frame = next(frames)
    assert frame.rgb[0, 0].tolist() == [200, 0, 0] and frame.stamp_s == 5.0
    assert np.isnan(frame.depth_m[0, 0]) and frame.depth_m[1, 1] == pytest.approx(2.5)
    assert frame.intrinsics.width == 40 and frame.intrinsics.fx == 30.0
    frames.close()
    assert camera.closed
