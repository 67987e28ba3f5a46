"""Eq. (pf): the potential field at, inside and outside the activation radius."""

from __future__ import annotations

import numpy as np

from telekit.control.assist import potential_field
from telekit.control.config import AssistConfig


def test_inside_radius_moves_k_att_toward_target():
    p_t, p_g = np.array([0.5, 0.0, 0.3]), np.array([0.7, 0.1, 0.3])
    out = potential_field(p_t, p_g, AssistConfig(activation_radius_m=0.4, k_att=0.2))
    np.testing.assert_allclose(out, p_t + 0.2 * (p_g - p_t))


def test_at_radius_is_active_and_outside_is_identity():
    p_g = np.zeros(3)
    at = np.array([0.4, 0.0, 0.0])
    np.testing.assert_allclose(potential_field(at, p_g), 0.8 * at)
    outside = np.array([0.0, 0.4001, 0.0])
    np.testing.assert_array_equal(potential_field(outside, p_g), outside)


def test_no_grasp_frame_passes_reference_through():
    p_t = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(potential_field(p_t, None), p_t)


def test_operator_can_always_pull_away():
    rng = np.random.default_rng(0)
    config = AssistConfig()
    p_g = np.array([0.8, 0.0, 0.4])
    for _ in range(2000):
        p_t = p_g + rng.uniform(-0.6, 0.6, size=3)
        out = potential_field(p_t, p_g, config)
        distance = np.linalg.norm(p_g - p_t)
        # the correction never exceeds k_att times the distance, and never pushes away
        assert np.linalg.norm(out - p_t) <= config.k_att * distance + 1e-12
        assert np.linalg.norm(p_g - out) <= distance + 1e-12
        # moving the reference away moves the output away: the operator stays dominant
        farther = p_t + 0.05 * (p_t - p_g) / max(distance, 1e-9)
        assert np.linalg.norm(p_g - potential_field(farther, p_g, config)) >= \
            np.linalg.norm(p_g - out) - 1e-12
