"""Potential-field shared-control assistance (the paper's Eq. (pf))."""

from __future__ import annotations

import numpy as np

from telekit.control.config import AssistConfig

__all__ = ["potential_field"]


def potential_field(p_reference_body_m: np.ndarray, p_grasp_body_m: np.ndarray | None,
                    config: AssistConfig = AssistConfig()) -> np.ndarray:
    """Eq. (pf): p_t' = p_t + k_att (p_G − p_t) if ‖p_G − p_t‖ ≤ d_a, else p_t.

    Attractive only; the distance is measured from the operator's reference p_t (not from the
    end-effector), so the assist engages where the operator aims. With no grasp frame
    (``p_grasp_body_m`` None) the reference passes through unchanged. Both in the body frame.
    """
    p_t = np.asarray(p_reference_body_m, dtype=float)
    if p_grasp_body_m is None:
        return p_t.copy()
    offset = np.asarray(p_grasp_body_m, dtype=float) - p_t
    if np.linalg.norm(offset) <= config.activation_radius_m:
        return p_t + config.k_att * offset
    return p_t.copy()
