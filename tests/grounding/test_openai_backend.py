import base64
import threading

import numpy as np
import pytest
from grounding_http import REPLY, LoopbackServer

from telekit.errors import UserError
from telekit.grounding.backends import OpenAIGrounder, OpenAIGrounderConfig
from telekit.grounding.detection import GROUNDERS, GroundingError
from telekit.grounding.frames import frame_from_image


def _image():
    rng = np.random.default_rng(0)
    return rng.integers(0, 255, size=(120, 160, 3), dtype=np.uint8)


def _grounder(server, **kw):
    cfg = dict(base_url=server.base_url, model="qwen3-vl", api_key_env="TELEKIT_TEST_KEY",
               retries=2, retry_backoff_s=0.0, timeout_s=5.0)
    cfg.update(kw)
    return OpenAIGrounder(OpenAIGrounderConfig(**cfg))


def test_request_content_and_parsed_detection(monkeypatch):
    monkeypatch.setenv("TELEKIT_TEST_KEY", "sk-secret-123")
    with LoopbackServer([(200, REPLY, None)]) as server:
        det = _grounder(server).ground(frame_from_image(_image()), "wheel valve")
    path, headers, body = server.requests[0]
    assert path == "/v1/chat/completions"
    assert headers["Authorization"] == "Bearer sk-secret-123"
    assert body["model"] == "qwen3-vl" and body["temperature"] == 0
    image_part, text_part = body["messages"][0]["content"]
    url = image_part["image_url"]["url"]
    assert url.startswith("data:image/jpeg;base64,")
    assert base64.b64decode(url.split(",", 1)[1])[:2] == b"\xff\xd8"
    assert "wheel valve" in text_part["text"] and "0 to 1000" in text_part["text"]
    np.testing.assert_allclose(det.bbox_px, [40, 30, 120, 90])
    np.testing.assert_allclose(det.points_px, [[80, 31.2], [80, 60]])
    assert det.label == "wheel valve" and det.backend == "openai"


def test_no_key_no_auth_header(monkeypatch):
    monkeypatch.delenv("TELEKIT_TEST_KEY", raising=False)
    with LoopbackServer([(200, REPLY, None)]) as server:
        _grounder(server).ground(frame_from_image(_image()), "valve")
    assert "Authorization" not in server.requests[0][1]


def test_server_error_is_retried_then_succeeds():
    with LoopbackServer([(500, "", None), (503, "", None), (200, REPLY, None)]) as server:
        det = _grounder(server).ground(frame_from_image(_image()), "valve")
    assert len(server.requests) == 3 and det.score == pytest.approx(0.87)


def test_persistent_500_gives_up(monkeypatch):
    monkeypatch.setenv("TELEKIT_TEST_KEY", "sk-secret-123")
    with LoopbackServer([(500, "", None)] * 3) as server:
        with pytest.raises(GroundingError, match="HTTP 500") as info:
            _grounder(server).ground(frame_from_image(_image()), "valve")
    assert len(server.requests) == 3
    assert "sk-secret" not in str(info.value)


def test_timeout_is_retried_and_reported():
    release = threading.Event()
    with LoopbackServer([(200, REPLY, release), (200, REPLY, release)]) as server:
        with pytest.raises(GroundingError, match="within 0.2 s"):
            _grounder(server, timeout_s=0.2, retries=1).ground(frame_from_image(_image()), "v")
        release.set()
    assert len(server.requests) == 2


def test_client_error_not_retried_and_empty_reply():
    with LoopbackServer([(400, "", None)]) as server:
        with pytest.raises(GroundingError, match="HTTP 400"):
            _grounder(server).ground(frame_from_image(_image()), "valve")
    assert len(server.requests) == 1
    with LoopbackServer([(200, "", None), (200, "Sorry, no valve here.", None)]) as server:
        with pytest.raises(GroundingError, match="empty reply"):
            _grounder(server).ground(frame_from_image(_image()), "valve")
        with pytest.raises(GroundingError, match="no JSON"):
            _grounder(server).ground(frame_from_image(_image()), "valve")


def test_unreachable_endpoint():
    with LoopbackServer([]) as server:
        url = server.base_url
    with pytest.raises(GroundingError, match="unreachable"):
        OpenAIGrounder(OpenAIGrounderConfig(base_url=url, model="m", retries=1,
                                            retry_backoff_s=0.0, timeout_s=1.0)
                       ).ground(frame_from_image(_image()), "valve")


def test_registry_and_config_errors():
    assert {"openai", "transformers"} <= set(GROUNDERS.names())
    with pytest.raises(UserError, match="--base-url"):
        GROUNDERS.make("openai", base_url="localhost:8000", model="m")
    with pytest.raises(UserError, match="--coords"):
        GROUNDERS.make("openai", base_url="http://127.0.0.1:1/v1", model="m", coords="xy")
    with pytest.raises(UserError, match="--model-path"):
        GROUNDERS.make("transformers")
    with pytest.raises(UserError, match="not a folder"):
        GROUNDERS.make("transformers", model_path="/nonexistent/qwen")
