import numpy as np

from telekit.grounding.latch import GraspFrameLatch, LatchConfig, grasp_frame_pose


def _latch():
    latch = GraspFrameLatch(LatchConfig(move_threshold_m=0.04, consecutive=4))
    latch.latch(grasp_frame_pose(np.array([1.0, 0.2, 0.8]), [1.0, 0.0, 0.0]), 0.0)
    return latch


def test_noise_does_not_move_g():
    latch = _latch()
    rng = np.random.default_rng(1)
    for i in range(200):
        noise = rng.normal(0.0, 0.01, 3)
        # occasional gross outliers (a bad mask), never several in a row agreeing
        if i % 17 == 0:
            noise = rng.normal(0.0, 0.3, 3)
        assert not latch.update(np.array([1.0, 0.2, 0.8]) + noise, i * 0.4)
    np.testing.assert_allclose(latch.frame.p_world_m, [1.0, 0.2, 0.8])
    assert latch.frame.relatches == 0


def test_real_displacement_relatches_after_k_frames():
    latch = _latch()
    moved = np.array([1.0, 0.35, 0.8])
    rng = np.random.default_rng(2)
    results = [latch.update(moved + rng.normal(0.0, 0.005, 3), i) for i in range(6)]
    assert results[:3] == [False, False, False] and results[3]
    np.testing.assert_allclose(latch.frame.p_world_m, moved, atol=0.01)
    assert latch.frame.relatches == 1 and latch.frame.latched_at_s == 3
    np.testing.assert_allclose(latch.frame.world_T_grasp[:3, 2], [1.0, 0.0, 0.0])


def test_disagreeing_outliers_do_not_relatch():
    latch = _latch()
    far = [np.array([1.5, 0.2, 0.8]), np.array([1.0, -0.4, 0.8]), np.array([1.0, 0.2, 0.2]),
           np.array([0.4, 0.2, 0.8]), np.array([1.5, 0.2, 0.8])]
    assert not any(latch.update(p, i) for i, p in enumerate(far))
    np.testing.assert_allclose(latch.frame.p_world_m, [1.0, 0.2, 0.8])
