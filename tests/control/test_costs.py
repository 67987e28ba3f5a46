"""Cost terms: collision culling is exact, the body's boxes count, the penetration shape."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from telekit.control.config import SelfCollisionCostConfig, WorldCollisionCostConfig
from telekit.control.costs import SelfCollisionCost, WorldCollisionCost, smoothed_penetration
from telekit.control.kinematics import TorchKinematics
from telekit.geometry.distance_grid import DistanceGrid
from telekit.geometry.primitives import Primitive
from telekit.mapping.query import TorchDistanceField
from telekit.robot.model import load_robot_model, urdf_collision_shapes

CPU = torch.device("cpu")


@pytest.fixture(scope="module")
def setup():
    model = load_robot_model()
    kin = TorchKinematics(model, dtype=torch.float64)
    rng = np.random.default_rng(0)
    q = rng.uniform(model.joint_lower_rad, model.joint_upper_rad, size=(1500, 6))
    return model, kin, kin.forward(torch.as_tensor(q.T))


def test_smoothed_penetration_shape():
    d = torch.tensor([0.2, 0.1, 0.05, 0.0, -0.1])
    np.testing.assert_allclose(smoothed_penetration(d, 0.1).numpy(),
                               [0.0, 0.0, 0.05 ** 2 / 0.2, 0.05, 0.15], atol=1e-7)


def test_self_collision_culling_is_exact_and_counts_body_boxes(setup):
    model, kin, fk = setup
    cost = SelfCollisionCost(SelfCollisionCostConfig(), model, CPU, torch.float64)
    links = kin.sphere_links_index
    ours = cost.state_cost(kin.sphere_states(fk.body_R_link[links], fk.p_link_body_m[links]))
    spheres = model.spheres
    radii = spheres.radii_m + spheres.buffer_m
    p = fk.p_spheres_body_m.numpy()
    pairs = spheres.self_collision_pairs()
    d = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1) - \
        (radii[pairs[:, 0]] + radii[pairs[:, 1]])[:, None]
    arm = smoothed_penetration(torch.as_tensor(d), 0.02).sum(0)
    checked = [k for k, n in enumerate(spheres.link_names) if n not in spheres.body_ignore_links]
    body = torch.zeros_like(arm)
    for kind, size, pose in urdf_collision_shapes(model.urdf_path)["body"]:
        box = Primitive(kind, size, pose)
        db = box.sdf(p[checked].transpose(0, 2, 1).reshape(-1, 3)).reshape(len(checked), -1)
        body += smoothed_penetration(torch.as_tensor(db - radii[checked][:, None]), 0.02).sum(0)
    torch.testing.assert_close(ours, arm + body)
    assert (body > 0).any(), "some random configurations must hit the body or legs"
    ready = kin.forward(torch.as_tensor([[0.0, -1.83, 2.566, 0.0, -0.736, 0.0]]).T)
    assert cost.state_cost(kin.sphere_states(ready.body_R_link[links],
                                             ready.p_link_body_m[links])).item() == 0.0


def test_world_collision_culling_is_exact(setup):
    model, kin, fk = setup
    ball = Primitive("sphere", (0.25,), np.array([[1, 0, 0, 0.6], [0, 1, 0, 0.0],
                                                  [0, 0, 1, 0.2], [0, 0, 0, 1.0]]))
    axes = [np.arange(-1.0, 1.31, 0.05)] * 3
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    grid = DistanceGrid(sdf_m=ball.sdf(centres).astype(np.float32),
                        origin_world_m=[-1.0, -1.0, -1.0], voxel_size_m=0.05)
    field = TorchDistanceField.from_grid(grid, dtype=torch.float64)
    cost = WorldCollisionCost(WorldCollisionCostConfig(), model, CPU, torch.float64)
    links = kin.sphere_links_index
    eye, zero = torch.eye(3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64)
    ours = cost.state_cost(kin.sphere_states(fk.body_R_link[links], fk.p_link_body_m[links]),
                           eye, zero, field, 0.10)
    every = smoothed_penetration(cost.distances(fk.p_spheres_body_m, eye, zero, field), 0.10)
    torch.testing.assert_close(ours, every.sum(0))
    assert (every.sum(0) > 0).float().mean() > 0.05
    per_link = torch.zeros_like(ours)  # the same sums in the same order: bit for bit
    for rows in cost._links:
        per_link += every[rows].sum(0)
    assert torch.equal(ours, per_link)
    assert (every == 0).float().mean() > 0.5  # most sphere states cost 0: culling has work
