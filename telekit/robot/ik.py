"""Local numeric inverse kinematics of the tool point on the numpy kinematic tree.

Used by the simulated grasp-service stand-in and by tests to build scripted configurations;
the controller itself never needs IK (MPPI optimises joint motion directly).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from telekit.robot.model import RobotModel

__all__ = ["solve_tool_ik"]


def solve_tool_ik(model: RobotModel, p_tool_body_m: np.ndarray, seed_rad: np.ndarray,
                  tool_x_body: np.ndarray | None = None, tool_z_body: np.ndarray | None = None,
                  orientation_weight: float = 0.01) -> np.ndarray:
    """Joint angles near ``seed_rad`` that put the tool at ``p_tool_body_m`` (body frame).

    ``tool_x_body``/``tool_z_body`` optionally ask the tool's x axis (pointing out of the
    claw) and z axis (the finger's opening side) to align with given unit vectors.
    """
    lower, upper = model.joint_lower_rad, model.joint_upper_rad
    target = np.asarray(p_tool_body_m, float)

    def error(q: np.ndarray) -> float:
        body_T_tool = model.body_T_link(q)[model.tool_link]
        cost = float(np.sum((body_T_tool[:3, 3] - target) ** 2))
        if tool_x_body is not None:
            cost += orientation_weight * float(np.sum((body_T_tool[:3, 0] - tool_x_body) ** 2))
        if tool_z_body is not None:
            cost += orientation_weight * float(np.sum((body_T_tool[:3, 2] - tool_z_body) ** 2))
        return cost

    seed = np.clip(np.asarray(seed_rad, float), lower, upper)
    return minimize(error, seed, bounds=list(zip(lower, upper, strict=True))).x
