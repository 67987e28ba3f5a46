"""Torch FK against pybullet and against the numpy kinematic tree."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import torch

from telekit.control.kinematics import TorchKinematics
from telekit.robot.interface import ARM_JOINTS, GRIPPER_JOINT
from telekit.robot.model import load_robot_model


@pytest.fixture(scope="module")
def model():
    return load_robot_model()


def _random_configs(model, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(model.joint_lower_rad, model.joint_upper_rad, size=(count, 6))


def test_fk_matches_pybullet(model):
    kin = TorchKinematics(model, dtype=torch.float64)
    configs = _random_configs(model, 20)
    finger = -0.7
    out = kin.forward(torch.as_tensor(configs.T), finger)
    client = pb.connect(pb.DIRECT)
    try:
        robot = pb.loadURDF(str(model.urdf_path), useFixedBase=True,
                            flags=pb.URDF_USE_IMPLICIT_CYLINDER, physicsClientId=client)
        joints, links = {}, {}
        for j in range(pb.getNumJoints(robot, physicsClientId=client)):
            info = pb.getJointInfo(robot, j, physicsClientId=client)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        for b, q in enumerate(configs):
            for name, angle in zip(ARM_JOINTS, q, strict=True):
                pb.resetJointState(robot, joints[name], angle, physicsClientId=client)
            pb.resetJointState(robot, joints[GRIPPER_JOINT], finger, physicsClientId=client)
            for i, link in enumerate(kin.links):
                state = pb.getLinkState(robot, links[link], computeForwardKinematics=True,
                                        physicsClientId=client)
                position = np.array(state[4])
                rotation = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
                assert np.abs(out.p_link_body_m[i, :, b].numpy() - position).max() <= 1e-5, link
                assert np.abs(out.body_R_link[i, :, :, b].numpy() - rotation).max() <= 1e-5, link
    finally:
        pb.disconnect(client)


def test_spheres_follow_their_links(model):
    kin = TorchKinematics(model, dtype=torch.float64)
    configs = _random_configs(model, 8, seed=1)
    out = kin.forward(torch.as_tensor(configs.T), -0.3)
    spheres = model.spheres
    for b, q in enumerate(configs):
        poses = model.tree.forward(dict(zip(ARM_JOINTS, q, strict=True)) | {GRIPPER_JOINT: -0.3})
        expected = np.array([poses[link][:3, :3] @ c + poses[link][:3, 3]
                             for link, c in zip(spheres.link_names, spheres.centers_link_m,
                                                strict=True)])
        np.testing.assert_allclose(out.p_spheres_body_m[:, :, b].numpy(), expected, atol=1e-12)


def test_batched_equals_looped(model):
    kin = TorchKinematics(model, dtype=torch.float64)
    configs = torch.as_tensor(_random_configs(model, 6, seed=2).T)
    batched = kin.forward(configs).p_spheres_body_m
    for b in range(configs.shape[1]):
        single = kin.forward(configs[:, b:b + 1]).p_spheres_body_m[..., 0]
        torch.testing.assert_close(batched[..., b], single)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_fk_cuda_matches_cpu(model):
    configs = torch.as_tensor(_random_configs(model, 64, seed=3).T, dtype=torch.float32)
    cpu = TorchKinematics(model).forward(configs).p_spheres_body_m
    gpu = TorchKinematics(model, device="cuda").forward(configs.cuda()).p_spheres_body_m
    torch.testing.assert_close(gpu.cpu(), cpu, atol=1e-5, rtol=0)


def test_general_joint_path_equals_the_axis_aligned_one(model):
    """Joints with a rotated origin or an oblique axis take the general Rodrigues path; forced
    onto it, the Spot arm (all axis-aligned) gives the same poses."""
    fast = TorchKinematics(model, dtype=torch.float64, extra_links=("hand_optical",))
    general = TorchKinematics(model, dtype=torch.float64, extra_links=("hand_optical",))
    assert None in fast._axis  # the camera mount has a rotated origin
    general._axis = [None] * len(general._axis)
    configs = torch.as_tensor(_random_configs(model, 16, seed=4).T)
    a, b = fast.forward(configs, -0.4), general.forward(configs, -0.4)
    torch.testing.assert_close(a.body_R_link, b.body_R_link, atol=1e-12, rtol=0)
    torch.testing.assert_close(a.p_link_body_m, b.p_link_body_m, atol=1e-12, rtol=0)
    torch.testing.assert_close(a.p_spheres_body_m, b.p_spheres_body_m, atol=1e-12, rtol=0)
