"""Simulated stand-in for Spot's onboard grasp service (ManipulationApi PickObjectInImage).

Seeded with a pixel of the hand image, it back-projects the pixel with the measured depth, then
does what the real service does for the last centimetres: a straight approach from a pre-grasp
pose along the camera's horizontal viewing direction, the claw rolled so that its jaws close
across the object's narrower extent at the pixel (measured in the depth image, as the real
service plans from depth), closure.
Its failure source is the one the paper reports: the depth at the grasp pixel is measured with
noise and occasional outliers, which misplaces the grasp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telekit.geometry.camera import deproject_pixels
from telekit.geometry.transforms import transform_points
from telekit.robot.ik import solve_tool_ik
from telekit.robot.interface import CameraFrame, GraspResult

__all__ = ["GraspServiceConfig", "simulated_grasp_at_pixel"]


@dataclass(frozen=True)
class GraspServiceConfig:
    """Behaviour of the stand-in.

    Attributes:
        depth_error_std_m: Gaussian error of the depth measured at the grasp pixel.
        outlier_probability: chance that the depth is off by ``outlier_error_m`` (either sign).
        outlier_error_m: size of such an outlier.
        pregrasp_m: stand-off of the pre-grasp pose along the approach direction.
        push_in_m: how far past the measured point the tool goes before closing (the object
            ends up inside the jaws, not at their tips).
        approach_s: time for each of the two straight segments.
        close_s: time given to the claw to close.
        surface_step_m: a depth change larger than this between neighbouring pixels ends the
            object's surface when its extent at the grasp pixel is measured.
        max_extent_m: the longest extent measured (half of it each way from the pixel).
    """

    depth_error_std_m: float = 0.008
    outlier_probability: float = 0.3
    outlier_error_m: float = 0.05
    pregrasp_m: float = 0.10
    push_in_m: float = 0.04
    approach_s: float = 1.5
    close_s: float = 0.8
    surface_step_m: float = 0.02
    max_extent_m: float = 0.15


def _median_depth(depth_m: np.ndarray, u: int, v: int, half: int = 2) -> float | None:
    patch = depth_m[max(v - half, 0):v + half + 1, max(u - half, 0):u + half + 1]
    valid = patch[np.isfinite(patch) & (patch > 0)]
    return float(np.median(valid)) if valid.size else None


def surface_extent_m(frame: CameraFrame, pixel_uv: tuple[int, int], direction_world: np.ndarray,
                     config: GraspServiceConfig) -> float:
    """Length (m) of the object's surface through ``pixel_uv`` along a world direction: walk
    the depth image both ways from the pixel until the depth steps by more than
    ``config.surface_step_m`` (the object's edge) or ``config.max_extent_m`` is covered."""
    depth = frame.depth_m
    height, width = depth.shape
    u0, v0 = pixel_uv
    camera_R_world = frame.world_T_camera[:3, :3].T
    d = camera_R_world @ direction_world
    z = float(depth[v0, u0])
    step = np.array([d[0], d[1]]) * frame.intrinsics.fx  # pixels per metre along d, at depth 1
    if z <= 0 or np.linalg.norm(step) < 1e-9:
        return 0.0
    step /= np.linalg.norm(step)
    ends = []
    for sign in (1.0, -1.0):
        previous, (u, v) = z, (float(u0), float(v0))
        last = (u0, v0, z)
        for _ in range(int(config.max_extent_m / 2 * frame.intrinsics.fx / z)):  # each way
            u, v = u + sign * step[0], v + sign * step[1]
            iu, iv = int(round(u)), int(round(v))
            if not (0 <= iu < width and 0 <= iv < height):
                break
            current = float(depth[iv, iu])
            if current <= 0 or abs(current - previous) > config.surface_step_m:
                break
            previous, last = current, (iu, iv, current)
        ends.append(deproject_pixels(frame.intrinsics, np.array(last[:2], float), last[2]))
    return float(np.linalg.norm(ends[0] - ends[1]))


def _planned_roll_rad(frame: CameraFrame, pixel_uv: tuple[int, int], up: np.ndarray,
                      side: np.ndarray, config: GraspServiceConfig) -> float:
    """0 (claw level, jaws closing vertically) unless the object is taller than wide at the
    pixel: then π/2, so that the jaws close across it horizontally."""
    tall = surface_extent_m(frame, pixel_uv, up, config)
    wide = surface_extent_m(frame, pixel_uv, side, config)
    return np.pi / 2 if tall > wide else 0.0


def simulated_grasp_at_pixel(robot, frame: CameraFrame, pixel_uv: tuple[float, float],
                             rng: np.random.Generator, config: GraspServiceConfig,
                             control_dt_s: float = 0.02) -> GraspResult:
    """Run the stand-in on a SimRobot; blocks while simulated time advances. The claw's roll
    is planned from the depth image (:func:`surface_extent_m`)."""
    u, v = (int(round(c)) for c in pixel_uv)
    height, width = frame.depth_m.shape
    if not (0 <= u < width and 0 <= v < height):
        return GraspResult(False, "NOT_SENT", f"pixel {pixel_uv} outside the image")
    depth = _median_depth(frame.depth_m, u, v)
    if depth is None:
        return GraspResult(False, "NOT_SENT", "no valid depth at the grasp pixel")
    depth += rng.normal(0.0, config.depth_error_std_m)
    if rng.random() < config.outlier_probability:
        depth += config.outlier_error_m * rng.choice([-1.0, 1.0])
    point_camera = deproject_pixels(frame.intrinsics, np.array([u, v], float), depth)
    target_world = transform_points(frame.world_T_camera, point_camera)
    ray = target_world - frame.world_T_camera[:3, 3]
    approach = np.array([ray[0], ray[1], 0.0])
    approach /= max(np.linalg.norm(approach), 1e-9)
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(up, approach)
    roll_rad = _planned_roll_rad(frame, (u, v), up, side, config)
    # roll about the approach axis as the controller's φ counts it (+π/2: tool z to the right)
    tool_z = np.cos(roll_rad) * up - np.sin(roll_rad) * side
    world_T_body = robot.world_T_body()
    body_R_world = world_T_body[:3, :3].T

    def to_body(point_world):
        return body_R_world @ (point_world - world_T_body[:3, 3])

    orientation = {"tool_x_body": body_R_world @ approach, "tool_z_body": body_R_world @ tool_z}
    q_now = robot.joint_state().position_rad
    q_pre = solve_tool_ik(robot.model, to_body(target_world - approach * config.pregrasp_m),
                          q_now, **orientation)
    q_grasp = solve_tool_ik(robot.model, to_body(target_world + approach * config.push_in_m),
                            q_pre, **orientation)
    robot.command_gripper(1.0)
    for q_from, q_to in ((q_now, q_pre), (q_pre, q_grasp)):
        steps = max(1, int(config.approach_s / control_dt_s))
        for k in range(1, steps + 1):
            s = 0.5 - 0.5 * np.cos(np.pi * k / steps)  # smooth start and stop
            robot.command_joint_positions(q_from + s * (q_to - q_from))
            robot.step(control_dt_s)
    robot.command_gripper(0.0)
    for _ in range(max(1, int(config.close_s / control_dt_s))):
        robot.command_joint_positions(q_grasp)
        robot.step(control_dt_s)
    held = robot.held_object
    reason = f"holding {held}" if held else "closed on nothing (grasp point misplaced)"
    return GraspResult(held is not None, "GRASP_SUCCEEDED" if held else "GRASP_FAILED", reason,
                       target_world_m=target_world)
