"""Task outcomes come from physics: success, contact, missed grasp, timeout; the grasp-service
stand-in succeeds on good depth and fails on a depth outlier."""

from dataclasses import replace

import numpy as np
import pytest

from telekit.geometry.camera import PinholeIntrinsics, deproject_pixels, project_points
from telekit.geometry.transforms import invert_transform, make_transform, transform_points
from telekit.robot.ik import solve_tool_ik
from telekit.robot.interface import CameraFrame
from telekit.sim.grasp_service import GraspServiceConfig, surface_extent_m
from telekit.sim.sim_robot import SimConfig, SimRobot
from telekit.sim.tasks import TASKS, TaskMonitor

pytestmark = pytest.mark.sim

EXACT = GraspServiceConfig(depth_error_std_m=0.0, outlier_probability=0.0)


def run(robot, monitor, q, seconds):
    for _ in range(int(seconds / 0.02)):
        robot.command_joint_positions(q)
        robot.step(0.02)
        if monitor.update().outcome is not None:
            break
    return monitor.status


def grasp_pixel(robot, point_world):
    frame = robot.capture("hand")
    uv = project_points(frame.intrinsics,
                        transform_points(invert_transform(frame.world_T_camera), point_world))
    return frame, uv


def test_valve_success_after_a_service_grasp_and_a_quarter_turn():
    with SimRobot("valve", SimConfig(grasp_service=EXACT)) as robot:
        monitor = TaskMonitor(robot, TASKS.make("valve"))
        rim = robot.catalog.affordance_points_world_m(
            robot.scene_body("wheel_valve").info.object_id)[0]
        result = robot.grasp_at_pixel(*grasp_pixel(robot, rim))
        assert result.success and robot.held_object == "wheel_valve"
        assert monitor.update().grasped_at_s is not None
        # turn: carry the grasp point round the wheel axis (world x), the claw rolling with it
        centre = np.array(robot.scene.object("wheel_valve").position_m)
        grasp_offset = robot.world_T_link("tool")[:3, 3] - centre
        body = robot.world_T_body()[:3, 3]
        q = robot.joint_state().position_rad
        for angle in np.linspace(0.0, np.deg2rad(110), 23)[1:]:
            turn = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)],
                             [0, np.sin(angle), np.cos(angle)]])
            q = solve_tool_ik(robot.model, centre + turn @ grasp_offset - body, q,
                              tool_x_body=np.array([1.0, 0, 0]), tool_z_body=turn[:, 2],
                              orientation_weight=0.1)
            status = run(robot, monitor, q, 0.3)
            if status.outcome:
                break
        assert status.outcome == "success", status.detail
        assert status.turned_rad >= np.pi / 2


def _bar_frame(width_m: float, height_m: float, roll_rad: float = 0.0) -> CameraFrame:
    """A camera (rolled about its axis by ``roll_rad``) 0.5 m from a bar of the given size in
    front of a wall 1.5 m away; world z up, the camera looking along world +x."""
    intrinsics = PinholeIntrinsics(fx=400.0, fy=400.0, cx=159.5, cy=119.5, width=320,
                                   height=240)
    optical = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # x right, y down
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    world_R_camera = optical @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pixels = np.stack(np.meshgrid(np.arange(320), np.arange(240)), -1).reshape(-1, 2)
    rays_world = deproject_pixels(intrinsics, pixels.astype(float), np.ones(len(pixels))) \
        @ world_R_camera.T
    hit = rays_world / rays_world[:, :1] * 0.5  # where each ray meets the bar's plane x = 0.5
    on_bar = (np.abs(hit[:, 1]) <= width_m / 2) & (np.abs(hit[:, 2]) <= height_m / 2)
    depth_along_x = np.where(on_bar, 0.5, 1.5)
    depth = depth_along_x / rays_world[:, 0]  # optical-axis depth of the ray (its z = 1)
    world_T_camera = make_transform(world_R_camera, [0.0, 0.0, 0.0])
    return CameraFrame(camera="hand", stamp_s=0.0, rgb=np.zeros((240, 320, 3), np.uint8),
                       depth_m=depth.reshape(240, 320).astype(np.float32), segmentation=None,
                       intrinsics=intrinsics, world_T_camera=world_T_camera)


@pytest.mark.parametrize("roll_rad", [0.0, 0.7])
def test_the_service_measures_the_object_at_the_pixel_in_world_directions(roll_rad):
    frame = _bar_frame(0.04, 0.12, roll_rad)
    config = GraspServiceConfig()
    up, side = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    assert surface_extent_m(frame, (160, 120), up, config) == pytest.approx(0.12, abs=0.005)
    assert surface_extent_m(frame, (160, 120), side, config) == pytest.approx(0.04, abs=0.005)
    long_bar = _bar_frame(0.5, 0.03, roll_rad)  # longer than the jaws reach: capped
    assert surface_extent_m(long_bar, (160, 120), side, config) == pytest.approx(0.15, abs=0.01)


def test_depth_outlier_makes_the_service_miss():
    short = GraspServiceConfig(depth_error_std_m=0.0, outlier_probability=1.0,
                               outlier_error_m=0.08)
    with SimRobot("valve", SimConfig(grasp_service=short, noise_seed=3)) as robot:
        rim = robot.catalog.affordance_points_world_m(
            robot.scene_body("wheel_valve").info.object_id)[0]
        outcomes = set()
        for _ in range(2):  # one of the two signs misses for sure
            robot.reset_arm(np.array([robot.scene.ready_pose_rad[n] for n in
                                      ("arm_sh0", "arm_sh1", "arm_el0", "arm_el1", "arm_wr0",
                                       "arm_wr1")]))
            robot.command_gripper(1.0)
            run(robot, TaskMonitor(robot, TASKS.make("valve")), robot.joint_state().position_rad,
                0.6)
            outcomes.add(robot.grasp_at_pixel(*grasp_pixel(robot, rim)).success)
        assert False in outcomes


def test_touching_the_cone_is_a_contact_failure(valve_robot):
    monitor = TaskMonitor(valve_robot, TASKS.make("valve"))
    cone = np.array(valve_robot.scene.object("cone_left").position_m) + [0, 0, 0.35]
    q = solve_tool_ik(valve_robot.model, cone - valve_robot.world_T_body()[:3, 3],
                      valve_robot.joint_state().position_rad)
    status = run(valve_robot, monitor, q, 3.0)
    assert status.outcome == "contact" and "cone_left" in status.contacts


def test_closing_on_nothing_is_a_missed_grasp_and_idling_times_out(valve_robot):
    monitor = TaskMonitor(valve_robot, TASKS.make("valve"))
    q = valve_robot.joint_state().position_rad
    valve_robot.command_gripper(1.0)
    assert run(valve_robot, monitor, q, 0.6).outcome is None  # the claw starts closed
    valve_robot.command_gripper(0.0)
    assert run(valve_robot, monitor, q, 1.0).outcome == "missed_grasp"
    quick = TaskMonitor(valve_robot, replace(TASKS.make("valve"), time_limit_s=0.5))
    valve_robot.command_gripper(1.0)
    assert run(valve_robot, quick, q, 1.0).outcome == "timeout"


def test_pick_success_requires_lift_and_rest_in_zone():
    with SimRobot("pick", SimConfig(grasp_service=EXACT)) as robot:
        monitor = TaskMonitor(robot, TASKS.make("pick"))
        drill_id = robot.scene_body("drill").info.object_id
        handle = robot.catalog.affordance_points_world_m(drill_id)[0]
        result = robot.grasp_at_pixel(*grasp_pixel(robot, handle))  # the roll is planned
        assert result.success, result.reason
        # rolled to the controller's φ = +π/2 (atan2(y_tool·z_body, z_tool·z_body)), the
        # roll the operator's hand commands for the drill when taking over
        body_r_tool = robot.world_T_body()[:3, :3].T @ robot.world_T_link("tool")[:3, :3]
        assert np.arctan2(body_r_tool[2, 1], body_r_tool[2, 2]) == pytest.approx(np.pi / 2,
                                                                                abs=0.2)
        body = robot.world_T_body()[:3, 3]
        zone = np.array(robot.scene.zones["place"].center_m)
        q = robot.joint_state().position_rad
        hold = robot.world_T_link("tool")[:3, :3]  # keep the drill upright while carrying it
        for waypoint in (handle + [0, 0, 0.2], zone + [0, 0, 0.3], zone + [0, 0, 0.12]):
            q = solve_tool_ik(robot.model, waypoint - body, q, tool_x_body=hold[:, 0],
                              tool_z_body=hold[:, 2], orientation_weight=0.1)
            status = run(robot, monitor, q, 2.0)
            assert status.outcome is None, status.detail
        assert status.lifted_m >= 0.10
        robot.command_gripper(1.0)
        status = run(robot, monitor, q, 3.0)
        assert status.outcome == "success", status.detail
