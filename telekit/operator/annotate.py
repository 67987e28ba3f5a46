"""Drawing of a tracked frame: skeleton, hand, the body frame's axes, status and gesture."""

from __future__ import annotations

import cv2
import numpy as np

from telekit.geometry.camera import PinholeIntrinsics, project_points
from telekit.operator.landmarks import HAND_CONNECTIONS, POSE_CONNECTIONS
from telekit.operator.tracker import TrackResult

__all__ = ["annotate_frame"]

_AXIS_COLOURS_RGB = ((230, 40, 40), (40, 200, 40), (40, 90, 240))  # x̂ red, ŷ green, ẑ blue


def _point(uv: np.ndarray) -> tuple[int, int] | None:
    if not np.all(np.isfinite(uv)) or np.any(np.abs(uv) > 1e5):
        return None
    return int(round(uv[0])), int(round(uv[1]))


def annotate_frame(rgb: np.ndarray, intrinsics: PinholeIntrinsics, result: TrackResult,
                   axis_length_m: float = 0.2, visibility_min: float = 0.5) -> np.ndarray:
    """A copy of ``rgb`` with the tracking result drawn on it."""
    image = np.ascontiguousarray(rgb.copy())
    landmarks = result.landmarks
    if landmarks is not None and landmarks.has_person:
        uv, visible = landmarks.pose_uv_px, landmarks.pose_visibility >= visibility_min
        for a, b in POSE_CONNECTIONS:
            pa, pb = _point(uv[a]), _point(uv[b])
            if visible[a] and visible[b] and pa and pb:
                cv2.line(image, pa, pb, (255, 255, 255), 2, cv2.LINE_AA)
        for i in np.flatnonzero(visible):
            if (p := _point(uv[i])) is not None:
                cv2.circle(image, p, 3, (255, 80, 0), -1, cv2.LINE_AA)
    if landmarks is not None and landmarks.hand_uv_px is not None:
        hand = landmarks.hand_uv_px
        for a, b in HAND_CONNECTIONS:
            pa, pb = _point(hand[a]), _point(hand[b])
            if pa and pb:
                cv2.line(image, pa, pb, (255, 220, 0), 1, cv2.LINE_AA)
    if result.body_frame is not None:
        origin = result.body_frame.origin_camera_m
        ends = origin + axis_length_m * result.body_frame.camera_R_body.T
        uv = project_points(intrinsics, np.vstack([origin, ends]))
        start = _point(uv[0])
        for end, colour in zip(uv[1:], _AXIS_COLOURS_RGB, strict=True):
            if start and (stop := _point(end)):
                cv2.arrowedLine(image, start, stop, colour, 2, cv2.LINE_AA, tipLength=0.15)
    target = "-" if result.p_target_body_m is None else \
        " ".join(f"{v:+.2f}" for v in result.p_target_body_m)
    roll = "-" if result.roll_rad is None else f"{np.rad2deg(result.roll_rad):+.0f} deg"
    lines = (f"{result.status}  vertical: {result.vertical_axis or '-'}  s={result.scale:.2f}",
             f"p_target [m]: {target}   roll: {roll}",
             f"gesture: {result.gesture}  mode: {result.mode}  gripper: {result.gripper}"
             + (f"  {' '.join(result.events)}" if result.events else ""))
    cv2.rectangle(image, (0, 0), (image.shape[1] - 1, 8 + 18 * len(lines)), (0, 0, 0), -1)
    for row, text in enumerate(lines):
        cv2.putText(image, text, (6, 18 + 18 * row), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    return image
