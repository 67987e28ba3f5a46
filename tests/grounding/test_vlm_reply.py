import numpy as np
import pytest

from telekit.grounding.detection import GroundingError
from telekit.grounding.reply import (
    detection_from_entries,
    extract_json,
    parse_grounding_reply,
    smart_resize,
)

SIZE = (640, 480)


def test_fenced_list_rel1000_converts_to_pixels():
    text = ('Here you go:\n```json\n[{"bbox_2d": [100, 200, 500, 750], "label": "wheel valve",'
            ' "score": 0.9, "points_2d": [[300, 250]]}]\n```')
    (entry,) = parse_grounding_reply(text, SIZE)
    np.testing.assert_allclose(entry.bbox_px, [64, 96, 320, 360])
    np.testing.assert_allclose(entry.points_px, [[192, 120]])
    assert entry.label == "wheel valve" and entry.score == pytest.approx(0.9)


def test_bare_object_and_bbox_only():
    (entry,) = parse_grounding_reply('{"bbox_2d": [0, 0, 1000, 1000], "label": "drill"}', SIZE)
    np.testing.assert_allclose(entry.bbox_px, [0, 0, 639, 479])
    assert entry.points_px.shape == (0, 2) and entry.score is None


def test_point_only_and_list_of_points():
    text = '[{"point_2d": [500, 500], "label": "handle"}, {"points": [[10, 10], [20, 30]]}]'
    entries = parse_grounding_reply(text, SIZE)
    assert entries[0].bbox_px is None
    np.testing.assert_allclose(entries[0].points_px, [[320, 240]])
    np.testing.assert_allclose(entries[1].points_px, [[6.4, 4.8], [12.8, 14.4]])
    det = detection_from_entries(entries, "openai", 0.1, SIZE)
    assert det.bbox_px is None and len(det.points_px) == 3


def test_truncated_list_repairs_to_last_complete_entry():
    text = ('```json\n[{"bbox_2d": [10, 20, 30, 40], "label": "a"}, {"bbox_2d": [50, 60, 70, 80],'
            ' "label": "b"}, {"bbox_2d": [1, 2, 3')
    entries = parse_grounding_reply(text, (1000, 1000))
    assert [e.label for e in entries] == ["a", "b"]


def test_truncated_object_and_trailing_text():
    value = extract_json('{"bbox_2d": [1, 2, 3, 4], "label": "x", "points_2d": [[1, 2], [3,')
    assert value["bbox_2d"] == [1, 2, 3, 4] and value["points_2d"] == [[1, 2]]
    assert extract_json('[{"point_2d": [1, 2]}] I found one valve.') == [{"point_2d": [1, 2]}]
    assert extract_json('[{"point_2d": [1, 2],},\n]') == [{"point_2d": [1, 2]}]


def test_smart_resize_rule():
    assert smart_resize(480, 640) == (476, 644)
    h, w = smart_resize(4000, 6000, max_pixels=1280 * 28 * 28)
    assert h % 28 == 0 and w % 28 == 0 and h * w <= 1280 * 28 * 28
    h, w = smart_resize(20, 30)
    assert h % 28 == 0 and w % 28 == 0 and h * w >= 4 * 28 * 28


def test_abs_mode_scales_from_resized_input():
    # 640×480 → model input 644×476: an absolute box on the input maps back proportionally.
    (entry,) = parse_grounding_reply('[{"bbox_2d": [0, 0, 644, 476]}]', SIZE, coords="abs")
    np.testing.assert_allclose(entry.bbox_px, [0, 0, 639, 479])
    (entry,) = parse_grounding_reply('[{"point_2d": [322, 238]}]', SIZE, coords="abs")
    np.testing.assert_allclose(entry.points_px, [[320, 240]], atol=1e-9)


def test_detection_picks_best_scored_box_and_keeps_inner_points():
    text = ('[{"bbox_2d": [0, 0, 100, 100], "score": 0.2}, {"bbox_2d": [500, 500, 900, 900], '
            '"score": 0.8, "points_2d": [[600, 600]]}, {"point_2d": [700, 700]}, '
            '{"point_2d": [50, 50]}]')
    det = detection_from_entries(parse_grounding_reply(text, (1000, 1000)), "openai", 0.0,
                                 (1000, 1000))
    np.testing.assert_allclose(det.bbox_px, [500, 500, 900, 900])
    np.testing.assert_allclose(det.points_px, [[600, 600], [700, 700]])
    assert det.score == pytest.approx(0.8)


@pytest.mark.parametrize("text", ["", "   ", "I cannot see any valve.", "[]", "{}",
                                  '[{"label": "valve"}]', "```json\n[{\"bbox_2d\": [1,",
                                  '[{"bbox_2d": [1, 2, 3]}]', "{not json at all"])
def test_garbage_raises(text):
    with pytest.raises(GroundingError):
        parse_grounding_reply(text, SIZE)


def test_unknown_coords_mode():
    with pytest.raises(GroundingError, match="coordinate mode"):
        parse_grounding_reply("[]", SIZE, coords="normalized")
