"""The jaw grasp model: an attachment only when the object is between the closed jaws."""

import numpy as np
import pytest

from telekit.robot.ik import solve_tool_ik

pytestmark = pytest.mark.sim

LEVEL = {"tool_x_body": np.array([1.0, 0, 0]), "tool_z_body": np.array([0, 0, 1.0])}


def valve_id(robot):
    return robot.scene_body("wheel_valve").info.object_id


def drive(robot, q, seconds):
    for _ in range(int(seconds / 0.02)):
        robot.command_joint_positions(q)
        robot.step(0.02)


def move_tool_to(robot, point_world, seconds=1.5):
    body = robot.world_T_body()[:3, 3]
    q = solve_tool_ik(robot.model, point_world - body, robot.joint_state().position_rad, **LEVEL)
    drive(robot, q, seconds)
    return q


def test_closing_on_the_rim_grasps_and_turns_the_valve(valve_robot):
    robot = valve_robot
    rim_top = robot.catalog.affordance_points_world_m(valve_id(robot))[0]
    robot.command_gripper(1.0)
    move_tool_to(robot, rim_top + [-0.10, 0, 0])
    q = move_tool_to(robot, rim_top)
    robot.drain_log()
    robot.command_gripper(0.0)
    drive(robot, q, 1.0)
    touched, events = robot.drain_log()
    assert robot.held_object == "wheel_valve"
    assert [e.kind for e in events] == ["grasped"]
    assert touched <= {"wheel_valve"}
    start = robot.joint_angle_rad("wheel_valve")
    turned = q.copy()
    for k in range(100):
        turned[5] = q[5] + 1.5 * min(1.0, k / 60)
        robot.command_joint_positions(turned)
        robot.step(0.02)
    assert abs(robot.joint_angle_rad("wheel_valve") - start) > np.deg2rad(20)
    robot.command_gripper(1.0)
    drive(robot, turned, 0.5)
    assert robot.held_object is None
    assert [e.kind for e in robot.drain_log()[1]] == ["released"]


def test_closing_in_free_space_is_a_grasp_on_nothing(valve_robot):
    robot = valve_robot
    robot.command_gripper(1.0)
    drive(robot, robot.joint_state().position_rad, 0.5)
    robot.drain_log()
    robot.command_gripper(0.0)
    drive(robot, robot.joint_state().position_rad, 1.0)
    assert robot.held_object is None
    assert [e.kind for e in robot.drain_log()[1]] == ["closed_on_nothing"]


def test_touching_the_rim_with_one_jaw_only_is_no_grasp(valve_robot):
    robot = valve_robot
    rim_top = robot.catalog.affordance_points_world_m(valve_id(robot))[0]
    robot.command_gripper(1.0)
    move_tool_to(robot, rim_top + [-0.10, 0, 0.05])
    q = move_tool_to(robot, rim_top + [0.0, 0, 0.05])  # 5 cm above the rim: nothing between
    robot.command_gripper(0.0)
    drive(robot, q, 1.0)
    assert robot.held_object is None


def test_closing_onto_the_rim_tip_and_opening_again_is_a_missed_grasp(valve_robot):
    """The claw stops 2 cm short of the rim (a depth misjudgement): the finger closes onto the
    rim at the jaws' tips, holds nothing, and is opened again: one missed grasp."""
    from telekit.sim.tasks import TASKS, TaskMonitor

    robot = valve_robot
    monitor = TaskMonitor(robot, TASKS.make("valve"))
    rim_top = robot.catalog.affordance_points_world_m(valve_id(robot))[0]
    robot.command_gripper(1.0)
    move_tool_to(robot, rim_top + [-0.12, 0, 0.013])
    q = move_tool_to(robot, rim_top + [-0.02, 0, 0.013])
    assert monitor.update().outcome is None
    robot.command_gripper(0.0)
    drive(robot, q, 1.0)
    touched, events = robot.drain_log()
    assert robot.held_object is None and "wheel_valve" in touched
    assert events == []  # the finger stopped on the rim: neither a grasp nor fully closed
    robot.command_gripper(1.0)
    drive(robot, q, 0.2)
    status = monitor.update()
    assert status.outcome == "missed_grasp", status.detail
    assert status.detail == "the claw closed without holding the target and opened again"
