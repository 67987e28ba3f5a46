"""Cost terms of the arm rollout, one class per term, each with its config block.

Every term maps a :class:`RolloutState` (N particles × H steps, batch-last) to an (N, H)
cost; the rollout sums them. The four groups are the paper's (Sec. "Reactive motion
generation"): (i) Cartesian tracking, (ii) joint limits, (iii) smoothness, (iv) self- and
environment collision; a terminal stop term completes them (cuRobo's stop cost).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from telekit.control.config import (
    JointLimitCostConfig,
    SelfCollisionCostConfig,
    SmoothnessCostConfig,
    TerminalCostConfig,
    TrackingCostConfig,
    WorldCollisionCostConfig,
)
from telekit.control.distance import TorchGridDistance
from telekit.control.kinematics import KinematicsOutput
from telekit.robot.model import RobotModel, urdf_collision_shapes

__all__ = [
    "RolloutState", "smoothed_penetration", "TrackingCost", "JointLimitCost", "SmoothnessCost",
    "SelfCollisionCost", "WorldCollisionCost", "TerminalCost",
]


@dataclass(frozen=True)
class RolloutState:
    """Everything a cost term may read for one batch of rollouts.

    Attributes:
        q_rad, qd_rad_s, qdd_rad_s2: (6, N, H) joint positions, velocities, accelerations.
        fk: kinematics of ``q_rad`` flattened to B = N·H (batch-last).
        p_target_body_m: (3,) tracked tool position.
        roll_target_rad: tracked gripper roll φ.
        world_R_body: (3, 3), p_body_world_m: (3,) pose of the body in the world.
        field: distance field of the environment (world frame).
    """

    q_rad: torch.Tensor
    qd_rad_s: torch.Tensor
    qdd_rad_s2: torch.Tensor
    fk: KinematicsOutput
    tool_index: int
    p_target_body_m: torch.Tensor
    roll_target_rad: float
    world_R_body: torch.Tensor
    p_body_world_m: torch.Tensor
    field: TorchGridDistance

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.q_rad.shape[1:])  # type: ignore[return-value]


def smoothed_penetration(distance_m: torch.Tensor, activation_m: float) -> torch.Tensor:
    """cuRobo's collision cost of a signed distance d with activation η.

    0 for d > η, (η − d)²/(2η) for 0 < d ≤ η, η/2 − d for d ≤ 0 (continuous, C¹).
    """
    eta = activation_m
    quadratic = (eta - distance_m).clamp(min=0) ** 2 / (2 * eta)
    return torch.where(distance_m > 0, quadratic, eta / 2 - distance_m)


def tool_roll(body_r_tool: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(cos φ, sin φ) of the gripper roll about its x axis: φ = atan2(y_tool·z, z_tool·z)."""
    sin, cos = body_r_tool[2, 1], body_r_tool[2, 2]
    norm = torch.sqrt(sin * sin + cos * cos).clamp(min=1e-6)
    return cos / norm, sin / norm


class TrackingCost:
    """(i) w_p‖p_tool − p_ref‖ + w_φ(1 − cos(φ − φ_ref)) + w_a(1 − x_tool·a), terminal ×s."""

    def __init__(self, config: TrackingCostConfig, horizon: int,
                 device: torch.device, dtype: torch.dtype) -> None:
        self.config = config
        scale = torch.ones(horizon, dtype=dtype, device=device)
        scale[-1] += config.terminal_scale
        self._step_scale = scale
        axis = np.asarray(config.approach_axis_body, dtype=float)
        self._axis = torch.as_tensor(axis / np.linalg.norm(axis), dtype=dtype,
                                     device=device).view(3, 1)

    def __call__(self, s: RolloutState) -> torch.Tensor:
        c = self.config
        p_tool = s.fk.p_link_body_m[s.tool_index]
        r_tool = s.fk.body_R_link[s.tool_index]
        position = (p_tool - s.p_target_body_m.view(3, 1)).square().sum(0).sqrt()
        cos, sin = tool_roll(r_tool)
        roll = 1 - (cos * np.cos(s.roll_target_rad) + sin * np.sin(s.roll_target_rad))
        axis = 1 - (r_tool[:, 0] * self._axis).sum(0)
        cost = c.weight_position * position + c.weight_roll * roll + c.weight_axis * axis
        return cost.view(s.shape) * self._step_scale


class JointLimitCost:
    """(ii) Linear penalty beyond (limit − margin) for position, velocity and acceleration."""

    def __init__(self, config: JointLimitCostConfig, lower_rad: np.ndarray,
                 upper_rad: np.ndarray, max_velocity_rad_s: np.ndarray,
                 max_acceleration_rad_s2: float, device: torch.device,
                 dtype: torch.dtype) -> None:
        self.config = config
        as_col = lambda a: torch.as_tensor(np.asarray(a), dtype=dtype, device=device).view(-1, 1, 1)  # noqa: E731
        self._lower = as_col(lower_rad + config.position_margin_rad)
        self._upper = as_col(upper_rad - config.position_margin_rad)
        self._velocity = as_col(max_velocity_rad_s - config.velocity_margin_rad_s)
        self._acceleration = max_acceleration_rad_s2 - config.acceleration_margin_rad_s2

    def __call__(self, s: RolloutState) -> torch.Tensor:
        position = (s.q_rad - self._upper).clamp(min=0) + (self._lower - s.q_rad).clamp(min=0)
        velocity = (s.qd_rad_s.abs() - self._velocity).clamp(min=0)
        acceleration = (s.qdd_rad_s2.abs() - self._acceleration).clamp(min=0)
        return self.config.weight * (position + velocity + 0.1 * acceleration).sum(0)


class SmoothnessCost:
    """(iii) w_a‖q̈‖² + w_j‖(q̈_k − q̈_{k−1})/dt‖²."""

    def __init__(self, config: SmoothnessCostConfig, dt_s: float) -> None:
        self.config = config
        self.dt_s = dt_s

    def __call__(self, s: RolloutState) -> torch.Tensor:
        acceleration = s.qdd_rad_s2.square().sum(0)
        jerk = torch.zeros_like(acceleration)
        jerk[:, 1:] = ((s.qdd_rad_s2[..., 1:] - s.qdd_rad_s2[..., :-1]) / self.dt_s).square().sum(0)
        return self.config.weight_acceleration * acceleration + self.config.weight_jerk * jerk


class SelfCollisionCost:
    """(iv-a) Smoothed penetration of checked sphere pairs and of arm spheres in body boxes.

    Sphere radii include the model's buffer. Body boxes come from the URDF's collision
    geometry of the root link (``urdf_collision_shapes``); links listed in the sphere file's
    ``body_boxes_ignore`` (those mounted on the body) are not checked against them.
    """

    def __init__(self, config: SelfCollisionCostConfig, model: RobotModel, horizon: int,
                 device: torch.device, dtype: torch.dtype) -> None:
        self.config = config
        spheres = model.spheres
        radii = spheres.radii_m + spheres.buffer_m
        pairs = spheres.self_collision_pairs()
        self._i = torch.as_tensor(pairs[:, 0], device=device)
        self._j = torch.as_tensor(pairs[:, 1], device=device)
        self._pair_radius = torch.as_tensor(radii[pairs[:, 0]] + radii[pairs[:, 1]], dtype=dtype,
                                            device=device).view(-1, 1)
        checked = [k for k, link in enumerate(spheres.link_names)
                   if link not in spheres.body_ignore_links]
        self._body_spheres = torch.as_tensor(checked, device=device)
        self._body_radius = torch.as_tensor(radii[checked], dtype=dtype, device=device).view(-1, 1)
        boxes = [(size, pose) for kind, size, pose in
                 urdf_collision_shapes(model.urdf_path).get(model.tree.root, []) if kind == "box"]
        self._box_r = torch.as_tensor(np.array([p[:3, :3] for _, p in boxes]), dtype=dtype,
                                      device=device)  # (K, 3, 3) body_R_box
        self._box_p = torch.as_tensor(np.array([p[:3, 3] for _, p in boxes]), dtype=dtype,
                                      device=device)
        self._box_half = torch.as_tensor(np.array([s for s, _ in boxes]) / 2, dtype=dtype,
                                         device=device)
        self._boxes_aligned = all(np.allclose(p[:3, :3], np.eye(3)) for _, p in boxes)
        self._steps = torch.arange(0, horizon, config.horizon_stride, device=device)
        self._stride = config.horizon_stride

    def distances(self, p_spheres_body_m: torch.Tensor) -> torch.Tensor:
        """(P + K·S_b, B) signed surface distances of checked pairs and sphere–box pairs."""
        p = p_spheres_body_m
        pair = (p.index_select(0, self._i) - p.index_select(0, self._j)).square().sum(1).sqrt()
        pair = pair - self._pair_radius
        centres = p.index_select(0, self._body_spheres)  # (S_b, 3, B)
        box = []
        for k in range(len(self._box_p)):
            local = centres - self._box_p[k].view(1, 3, 1)
            if not self._boxes_aligned:
                local = torch.einsum("ji,sjb->sib", self._box_r[k], local)
            q = local.abs() - self._box_half[k].view(1, 3, 1)
            outside = q.clamp(min=0).square().sum(1).sqrt()
            box.append(outside + q.max(1).values.clamp(max=0) - self._body_radius)
        return torch.cat([pair] + box)

    def __call__(self, s: RolloutState) -> torch.Tensor:
        n, h = s.shape
        p = s.fk.p_spheres_body_m.view(-1, 3, n, h).index_select(3, self._steps)
        d = self.distances(p.reshape(p.shape[0], 3, -1))
        cost = smoothed_penetration(d, self.config.activation_m).sum(0).view(n, -1)
        out = torch.zeros(n, h, dtype=cost.dtype, device=cost.device)
        out[:, self._steps] = cost * self._stride
        return self.config.weight * out


class WorldCollisionCost:
    """(iv-b) Σ_spheres smoothed_penetration(ESDF(c) − r − buffer) against the distance field."""

    def __init__(self, config: WorldCollisionCostConfig, model: RobotModel, horizon: int,
                 device: torch.device, dtype: torch.dtype) -> None:
        self.config = config
        radii = model.spheres.radii_m + model.spheres.buffer_m
        self._radius = torch.as_tensor(radii, dtype=dtype, device=device).view(-1, 1)
        self._steps = torch.arange(0, horizon, config.horizon_stride, device=device)
        self._stride = config.horizon_stride

    def distances(self, p_spheres_body_m: torch.Tensor, world_R_body: torch.Tensor,
                  p_body_world_m: torch.Tensor, field: TorchGridDistance) -> torch.Tensor:
        """(S, B) signed distance of every sphere surface (centres (S, 3, B)) to the world."""
        n_spheres, _, batch = p_spheres_body_m.shape
        p_world = world_R_body @ p_spheres_body_m.transpose(0, 1).reshape(3, -1)
        p_world = p_world + p_body_world_m.view(3, 1)
        return field.distance(p_world).view(n_spheres, batch) - self._radius

    def __call__(self, s: RolloutState) -> torch.Tensor:
        n, h = s.shape
        p = s.fk.p_spheres_body_m
        if self._stride > 1:
            p = p.view(-1, 3, n, h).index_select(3, self._steps).reshape(p.shape[0], 3, -1)
        d = self.distances(p, s.world_R_body, s.p_body_world_m, s.field)
        cost = smoothed_penetration(d, self.config.activation_m).sum(0).view(n, -1)
        if self._stride == 1:
            return self.config.weight * cost
        out = torch.zeros(n, h, dtype=cost.dtype, device=cost.device)
        out[:, self._steps] = cost * self._stride
        return self.config.weight * out


class TerminalCost:
    """Stop cost: w‖q̇_H‖² at the last step, so every plan can come to rest."""

    def __init__(self, config: TerminalCostConfig) -> None:
        self.config = config

    def __call__(self, s: RolloutState) -> torch.Tensor:
        cost = torch.zeros(s.shape, dtype=s.q_rad.dtype, device=s.q_rad.device)
        cost[:, -1] = self.config.weight_velocity * s.qd_rad_s[..., -1].square().sum(0)
        return cost
