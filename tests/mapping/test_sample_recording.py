"""The committed sample recording is what ``mapping_scenes.write_sample_recording`` renders."""

from __future__ import annotations

import numpy as np
from mapping_scenes import SAMPLE_CAMERAS, write_sample_recording

from telekit.assets import asset_path
from telekit.io.recording import load_recording


def test_sample_recording_matches_its_generator(tmp_path):
    write_sample_recording(tmp_path / "rec")
    fresh = load_recording(tmp_path / "rec")
    committed = load_recording(asset_path("data", "sample_recording"))
    assert set(committed) == set(fresh) == set(SAMPLE_CAMERAS)
    for name, recording in committed.items():
        assert len(recording.frames) == len(fresh[name].frames) == 8
        for i in range(len(recording.frames)):
            np.testing.assert_allclose(recording.frames[i].world_T_camera,
                                       fresh[name].frames[i].world_T_camera, atol=1e-8)
            (rgb_a, depth_a), (rgb_b, depth_b) = recording.read(i), fresh[name].read(i)
            np.testing.assert_allclose(depth_a, depth_b, atol=1e-3)
            assert np.mean(np.abs(rgb_a.astype(int) - rgb_b)) < 1.0


def test_sample_recording_is_small():
    total = sum(p.stat().st_size for p in asset_path("data", "sample_recording").rglob("*")
                if p.is_file())
    assert total < 2_000_000
