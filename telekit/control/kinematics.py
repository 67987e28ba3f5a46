"""Batched forward kinematics in torch, built from the project's :class:`KinematicTree`.

One pass maps B arm configurations to the poses of the links the controller needs (the
collision-sphere links, the tool and their ancestors) and to the centres of every collision
sphere. The numbers come from the URDF through :mod:`telekit.robot.kinematics`; nothing is
copied. Works unchanged on CPU and CUDA.

Tensors are **batch-last** ((..., B)): on a CPU, element-wise work over a long contiguous
last axis is an order of magnitude faster than over trailing 3×3 blocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from telekit.robot.interface import ARM_JOINTS, GRIPPER_JOINT
from telekit.robot.model import RobotModel

__all__ = ["TorchKinematics", "KinematicsOutput", "SphereStates", "link_bounding_balls"]


@dataclass(frozen=True)
class KinematicsOutput:
    """FK of B configurations, everything in the body frame.

    Attributes:
        body_R_link: (L, 3, 3, B) link orientations, links in ``TorchKinematics.links`` order.
        p_link_body_m: (L, 3, B) link origins.
        p_spheres_body_m: (S, 3, B) collision-sphere centres, spheres in the model's order.
    """

    body_R_link: torch.Tensor
    p_link_body_m: torch.Tensor
    p_spheres_body_m: torch.Tensor | None  #: None when computed with ``spheres=False``


@dataclass(frozen=True)
class SphereStates:
    """Collision geometry of M states (batch-last, body frame), as the collision costs read it.

    Attributes:
        p_spheres_body_m: (S, 3, M) sphere centres, in the model's sphere order.
        body_R_link: (L, 3, 3, M), p_link_body_m: (L, 3, M) poses of the sphere links.
        p_bounds_body_m: (L, 3, M) centres of the links' bounding balls (``link_bounding_balls``).
    """

    p_spheres_body_m: torch.Tensor
    body_R_link: torch.Tensor
    p_link_body_m: torch.Tensor
    p_bounds_body_m: torch.Tensor


def link_bounding_balls(model: RobotModel) -> tuple[list[str], list[slice], np.ndarray,
                                                     np.ndarray]:
    """Per sphere link: its sphere slice, and a ball (centre in the link frame, radius) that
    contains all its buffered spheres."""
    spheres = model.spheres
    radii = spheres.radii_m + spheres.buffer_m
    rows, centres, bounds = [], [], []
    for link in spheres.links:
        ids = [k for k, n in enumerate(spheres.link_names) if n == link]
        c = spheres.centers_link_m[ids]
        middle = (c.min(0) + c.max(0)) / 2
        rows.append(slice(ids[0], ids[-1] + 1))
        centres.append(middle)
        bounds.append(np.max(np.linalg.norm(c - middle, axis=1) + radii[ids]))
    return spheres.links, rows, np.array(centres), np.array(bounds)


class TorchKinematics:
    """Forward kinematics of the arm for batches of joint angles (``ARM_JOINTS`` order).

    A joint whose origin has no rotation and whose axis is a coordinate axis ±e_k (every joint
    of the Spot arm) rotates two columns of its parent's orientation: R·Rot_k(q) keeps column k
    and turns columns (a, b) = (k+1, k+2) by q. Any other joint uses Rodrigues with the fixed
    origin rotation ``F`` folded in, ``F·Rot(a, q) = F + sin q·F[a]× + (1 − cos q)·F[a]×²``,
    and a full 3×3 product.

    Args:
        model: the robot model (URDF tree and collision spheres).
        device, dtype: where the tensors live.
        extra_links: further links to compute (e.g. ``("hand_optical",)``); the tool link,
            ``arm_link_wr1`` and every sphere link are always included.
    """

    def __init__(self, model: RobotModel, device: str | torch.device = "cpu",
                 dtype: torch.dtype = torch.float32, extra_links: tuple[str, ...] = ()) -> None:
        tree = model.tree
        self.device = torch.device(device)
        self.dtype = dtype
        wanted = set(model.spheres.link_names) | {model.tool_link, "arm_link_wr1"}
        wanted |= set(extra_links)
        parent_of = {j.child: j for j in tree.joints}
        needed = set()
        for link in wanted:
            while link != tree.root:
                needed.add(link)
                link = parent_of[link].parent
        joints = [j for j in tree.joints if j.child in needed]
        self.links: tuple[str, ...] = tuple(j.child for j in joints)
        index = {tree.root: -1} | {name: i for i, name in enumerate(self.links)}
        self._parent = [index[j.parent] for j in joints]
        # joint variable: arm joint 0..5, 6 for the gripper finger, -1 for a fixed joint
        variables = {name: i for i, name in enumerate(ARM_JOINTS)} | {GRIPPER_JOINT: 6}
        self._variable = []
        #: per joint: (k, sign) when F = I and the axis is sign·e_k (sign 0: a fixed joint), else
        #: None; and the non-zero components (j, t_j) of the origin's translation
        self._axis: list[tuple[int, int] | None] = []
        self._offset: list[list[tuple[int, float]]] = []
        local = []
        for joint in joints:
            if joint.kind == "prismatic":
                raise ValueError(f"joint {joint.name}: prismatic joints are not supported")
            moving = joint.kind in ("revolute", "continuous")
            self._variable.append(variables[joint.name] if moving else -1)
            x, y, z = joint.axis
            skew = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
            fixed = joint.parent_T_joint[:3, :3]
            # rows: 9 entries of the local rotation; columns: coefficients of [1, sin q, 1-cos q]
            local.append(np.stack([fixed.reshape(9), (fixed @ skew).reshape(9),
                                   (fixed @ skew @ skew).reshape(9)], axis=1))
            k = int(np.argmax(np.abs(joint.axis)))
            on_axis = np.allclose(np.abs(joint.axis), np.eye(3)[k], atol=1e-12)
            if not np.allclose(fixed, np.eye(3), atol=1e-12):
                self._axis.append(None)
            elif not moving:
                self._axis.append((0, 0))
            else:
                self._axis.append((k, int(np.sign(joint.axis[k]))) if on_axis else None)
            self._offset.append([(j, float(t)) for j, t in enumerate(joint.parent_T_joint[:3, 3])
                                 if t != 0.0])
        as_tensor = lambda a: torch.as_tensor(np.asarray(a), dtype=dtype, device=self.device)  # noqa: E731
        self._local = as_tensor(local)  # (J, 9, 3)
        self._identity = torch.eye(3, dtype=dtype, device=self.device).view(3, 3, 1)
        spheres = model.spheres
        self.sphere_link_index = torch.as_tensor([self.links.index(n) for n in spheres.link_names],
                                                 device=self.device)
        self._sphere_groups = []  # (sphere-link index, sphere slice, centres (n, 3))
        sphere_links = list(dict.fromkeys(spheres.link_names))
        for k, link in enumerate(sphere_links):
            ids = [i for i, n in enumerate(spheres.link_names) if n == link]
            if ids != list(range(ids[0], ids[-1] + 1)):
                raise ValueError(f"spheres of link {link} must be listed together")
            self._sphere_groups.append((k, slice(ids[0], ids[-1] + 1),
                                        as_tensor(spheres.centers_link_m[ids])))
        #: indices into ``links`` of the sphere links, in the model's sphere order
        self.sphere_links_index = torch.as_tensor([self.links.index(n) for n in sphere_links],
                                                  device=self.device)
        self._bound_centre_link = as_tensor(link_bounding_balls(model)[2])  # (L, 3)
        self.tool_index = self.links.index(model.tool_link)

    def link_index(self, name: str) -> int:
        return self.links.index(name)

    def forward(self, q_rad: torch.Tensor, gripper_rad: float = 0.0, spheres: bool = True
                ) -> KinematicsOutput:
        """FK of ``q_rad`` (6, B) (batch-last) with the finger joint at ``gripper_rad``; the
        sphere centres only with ``spheres`` (else see :meth:`sphere_centres`)."""
        batch = q_rad.shape[-1]
        options = {"dtype": self.dtype, "device": self.device}
        body_r_link = torch.empty(len(self.links), 3, 3, batch, **options)
        p_link = torch.empty(len(self.links), 3, batch, **options)
        for i, parent in enumerate(self._parent):
            parent_r = self._identity if parent < 0 else body_r_link[parent]
            p = p_link[i]
            if parent < 0:
                p.zero_()
            else:
                p.copy_(p_link[parent])
            for j, t in self._offset[i]:  # p = p_parent + R_parent t
                p.add_(parent_r[:, j], alpha=t)
            variable = self._variable[i]
            angle = q_rad[variable] if 0 <= variable < 6 else gripper_rad
            if self._axis[i] is None:
                body_r_link[i] = self._rotate(parent_r, i, variable, angle, batch)
            else:
                self._rotate_columns(parent_r, *self._axis[i], angle, out=body_r_link[i])
        centres = None
        if spheres:
            index = self.sphere_links_index
            centres = self.sphere_centres(body_r_link[index], p_link[index])
        return KinematicsOutput(body_R_link=body_r_link, p_link_body_m=p_link,
                                p_spheres_body_m=centres)

    @staticmethod
    def _rotate_columns(parent_r: torch.Tensor, k: int, sign: int,
                        angle: torch.Tensor | float, out: torch.Tensor) -> None:
        """out = parent_r·Rot(sign·e_k, angle): column k kept, columns (a, b) turned."""
        if sign == 0:  # a fixed joint without rotation
            out.copy_(parent_r)
            return
        out[:, k] = parent_r[:, k]
        if isinstance(angle, torch.Tensor):
            cos, sin = torch.cos(angle), sign * torch.sin(angle)
        else:
            cos, sin = math.cos(angle), sign * math.sin(angle)
        a, b = (k + 1) % 3, (k + 2) % 3
        col_a, col_b = parent_r[:, a], parent_r[:, b]
        torch.add(col_a * cos, col_b * sin, out=out[:, a])
        torch.sub(col_b * cos, col_a * sin, out=out[:, b])

    def _rotate(self, parent_r: torch.Tensor, i: int, variable: int,
                angle: torch.Tensor | float, batch: int) -> torch.Tensor:
        """parent_r·F·Rot(a, angle) of joint i in general (Rodrigues, one 3×3 product)."""
        if variable < 0:
            local = self._local[i][:, 0].view(3, 3, 1)
        elif isinstance(angle, torch.Tensor):
            basis = torch.stack([torch.ones_like(angle), torch.sin(angle), 1 - torch.cos(angle)])
            local = (self._local[i] @ basis).view(3, 3, batch)
        else:
            basis = self._local.new_tensor([1.0, math.sin(angle), 1 - math.cos(angle)])
            local = (self._local[i] @ basis).view(3, 3, 1)
        return (parent_r[:, :, None, :] * local[None, :, :, :]).sum(1)

    def sphere_states(self, body_r_link: torch.Tensor, p_link: torch.Tensor) -> SphereStates:
        """Spheres and bounding-ball centres from the sphere links' poses (L, 3, 3, M), (L, 3, M)
        in ``sphere_links_index`` order."""
        bounds = p_link + (body_r_link * self._bound_centre_link[:, None, :, None]).sum(2)
        return SphereStates(self.sphere_centres(body_r_link, p_link), body_r_link, p_link, bounds)

    def sphere_centres(self, body_r_link: torch.Tensor, p_link: torch.Tensor) -> torch.Tensor:
        """(S, 3, B) sphere centres from the sphere links' poses (L, 3, 3, B), (L, 3, B), in
        ``sphere_links_index`` order."""
        batch = p_link.shape[-1]
        centres = torch.empty(len(self.sphere_link_index), 3, batch, dtype=self.dtype,
                              device=self.device)
        for link, rows, centers in self._sphere_groups:
            # centre_body[s, i] = p_link[i] + sum_j R[i, j] c[s, j]
            r_t = body_r_link[link].transpose(0, 1).reshape(3, 3 * batch)
            torch.add(p_link[link][None], (centers @ r_t).view(-1, 3, batch), out=centres[rows])
        return centres
