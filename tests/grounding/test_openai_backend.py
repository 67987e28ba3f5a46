import base64
import http.server
import json
import threading

import numpy as np
import pytest

from telekit.errors import UserError
from telekit.grounding.backends import OpenAIGrounder, OpenAIGrounderConfig
from telekit.grounding.detection import GROUNDERS, GroundingError
from telekit.grounding.frames import frame_from_image

REPLY = '```json\n[{"bbox_2d": [250, 250, 750, 750], "label": "wheel valve", "score": 0.87, ' \
        '"points_2d": [[500, 260], [500, 500]]}]\n```'


class _Server:
    """A loopback chat-completions endpoint answering from a script of (status, text)."""

    def __init__(self, script):
        self.script = list(script)
        self.requests = []
        owner = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_POST(self):
                length = int(self.headers["Content-Length"])
                owner.requests.append((self.path, dict(self.headers),
                                       json.loads(self.rfile.read(length))))
                status, text, delay_event = owner.script.pop(0) if owner.script else (500, "", None)
                if delay_event is not None:
                    delay_event.wait(2.0)
                body = json.dumps({"choices": [{"message": {"role": "assistant",
                                                            "content": text}}]}).encode()
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(body)))
                    self.end_headers()
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    @property
    def base_url(self):
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(5.0)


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
    with _Server([(200, REPLY, None)]) as server:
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
    with _Server([(200, REPLY, None)]) as server:
        _grounder(server).ground(frame_from_image(_image()), "valve")
    assert "Authorization" not in server.requests[0][1]


def test_server_error_is_retried_then_succeeds():
    with _Server([(500, "", None), (503, "", None), (200, REPLY, None)]) as server:
        det = _grounder(server).ground(frame_from_image(_image()), "valve")
    assert len(server.requests) == 3 and det.score == pytest.approx(0.87)


def test_persistent_500_gives_up(monkeypatch):
    monkeypatch.setenv("TELEKIT_TEST_KEY", "sk-secret-123")
    with _Server([(500, "", None)] * 3) as server:
        with pytest.raises(GroundingError, match="HTTP 500") as info:
            _grounder(server).ground(frame_from_image(_image()), "valve")
    assert len(server.requests) == 3
    assert "sk-secret" not in str(info.value)


def test_timeout_is_retried_and_reported():
    release = threading.Event()
    with _Server([(200, REPLY, release), (200, REPLY, release)]) as server:
        with pytest.raises(GroundingError, match="within 0.2 s"):
            _grounder(server, timeout_s=0.2, retries=1).ground(frame_from_image(_image()), "v")
        release.set()
    assert len(server.requests) == 2


def test_client_error_not_retried_and_empty_reply():
    with _Server([(400, "", None)]) as server:
        with pytest.raises(GroundingError, match="HTTP 400"):
            _grounder(server).ground(frame_from_image(_image()), "valve")
    assert len(server.requests) == 1
    with _Server([(200, "", None), (200, "Sorry, no valve here.", None)]) as server:
        with pytest.raises(GroundingError, match="empty reply"):
            _grounder(server).ground(frame_from_image(_image()), "valve")
        with pytest.raises(GroundingError, match="no JSON"):
            _grounder(server).ground(frame_from_image(_image()), "valve")


def test_unreachable_endpoint():
    with _Server([]) as server:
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
