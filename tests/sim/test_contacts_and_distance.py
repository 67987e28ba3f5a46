"""Contacts with scene objects and the analytic ground-truth distance field."""

import numpy as np
import pybullet as pb
import pytest

from telekit.robot.ik import solve_tool_ik

pytestmark = pytest.mark.sim


def test_driving_the_arm_into_a_cone_is_a_contact(valve_robot):
    cone = np.array(valve_robot.scene.object("cone_left").position_m)
    inside_world = cone + [0.0, 0.0, 0.35]  # on the cone's axis, 35 cm up
    inside_body = inside_world - valve_robot.world_T_body()[:3, 3]
    q = solve_tool_ik(valve_robot.model, inside_body, valve_robot.joint_state().position_rad)
    assert np.linalg.norm(valve_robot.model.body_T_link(q)["tool"][:3, 3] - inside_body) < 0.01
    assert valve_robot.contacts() == []
    touched = set()
    for _ in range(150):
        valve_robot.command_joint_positions(q)
        valve_robot.step(0.02)
        touched |= {c.object_name for c in valve_robot.contacts()}
    assert "cone_left" in touched
    assert "wheel_valve" not in {c.object_name for c in valve_robot.contacts(("wheel_valve",))}


def test_ground_truth_distance_matches_pybullet_closest_points(valve_robot, rng):
    grid = valve_robot.ground_truth_distance_grid(voxel_size_m=0.05)
    probe = pb.createMultiBody(baseCollisionShapeIndex=pb.createCollisionShape(
        pb.GEOM_SPHERE, radius=0.001, physicsClientId=valve_robot.client),
        basePosition=[0, 0, -5], physicsClientId=valve_robot.client)
    bodies = {valve_robot.scene_body(o.name).body_id for o in valve_robot.scene.objects}
    lower, upper = grid.origin_world_m, grid.upper_world_m
    checked = 0
    for point in rng.uniform(lower, upper, size=(300, 3)):
        exact = min(p.sdf(point[None])[0] for p in valve_robot.primitives)
        if not 0.01 < exact < 0.3:
            continue
        pb.resetBasePositionAndOrientation(probe, point.tolist(), [0, 0, 0, 1],
                                           physicsClientId=valve_robot.client)
        closest = min(c[8] for b in bodies for c in pb.getClosestPoints(
            probe, b, 0.5, physicsClientId=valve_robot.client)) + 0.001
        # bullet's convex cone mesh has 32 facets and a collision margin of a few mm
        assert exact == pytest.approx(closest, abs=0.008)
        # the 5 cm grid interpolates the exact distance to within a voxel
        assert grid.query(point[None])[0] == pytest.approx(exact, abs=0.05)
        checked += 1
    assert checked > 50


def test_distance_grid_sign_and_exclusion(valve_robot):
    grid = valve_robot.ground_truth_distance_grid(voxel_size_m=0.025)
    cone = np.array(valve_robot.scene.object("cone_left").position_m)
    wheel_centre = np.array(valve_robot.scene.object("wheel_valve").position_m)
    assert grid.query((cone + [0, 0, 0.2])[None])[0] < -0.05      # inside the cone
    assert grid.query(np.array([[0.6, 0.0, 0.75]]))[0] > 0.2       # free space ahead of the arm
    rim = wheel_centre + [0, 0, 0.11]  # centre of the rim tube (12 mm radius)
    valve_shapes = [p for p in valve_robot.primitives if p.label == "wheel_valve"]
    assert min(p.sdf(rim[None])[0] for p in valve_shapes) == pytest.approx(-0.012, abs=1e-3)
    assert grid.query(rim[None])[0] < 0.01  # the 2.5 cm grid blurs the thin rim
    without_valve = valve_robot.ground_truth_distance_grid(voxel_size_m=0.025,
                                                           exclude=("wheel_valve",))
    assert without_valve.query(rim[None])[0] > 0.03
    assert grid.query(np.array([[50.0, 0, 0]]))[0] == grid.outside_m
