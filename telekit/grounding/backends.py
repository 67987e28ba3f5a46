"""VLM grounding backends: any OpenAI-compatible chat endpoint, or a local transformers model.

Both send the same prompt (box, confidence and a few candidate grasp points of the queried
object, as JSON) and parse the reply with :mod:`telekit.grounding.reply`.
"""

from __future__ import annotations

import base64
import json
import logging
import os
import socket
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from telekit.errors import UserError
from telekit.grounding.detection import GROUNDERS, Detection, GroundingError
from telekit.grounding.reply import (
    COORD_MODES,
    MAX_PIXELS,
    MIN_PIXELS,
    detection_from_entries,
    parse_grounding_reply,
)
from telekit.robot.interface import CameraFrame

__all__ = [
    "OpenAIGrounderConfig",
    "OpenAIGrounder",
    "TransformersGrounderConfig",
    "TransformersGrounder",
    "grounding_prompt",
    "jpeg_data_url",
]

LOG = logging.getLogger(__name__)

_COORD_SENTENCE = {
    "rel1000": "Coordinates are relative to the image: 0 to 1000 in x (left to right) and y "
               "(top to bottom).",
    "abs": "Coordinates are in pixels of the image you see.",
}


def grounding_prompt(prompt: str, coords: str, max_points: int = 3) -> str:
    """The instruction sent with the image (asks for box, confidence and grasp points)."""
    return (
        f'Locate "{prompt}" in the image. Reply with JSON only: a list with one entry per '
        f'instance, most confident first, each {{"bbox_2d": [x1, y1, x2, y2], "label": '
        f'"<short name>", "score": <confidence 0 to 1>, "points_2d": [[x, y], ...]}}, where '
        f"points_2d are up to {max_points} points on the object where a robot gripper should "
        f"grasp it, best first. {_COORD_SENTENCE[coords]} If it is not visible, reply []."
    )


def jpeg_data_url(rgb: np.ndarray, quality: int = 90) -> str:
    """``data:image/jpeg;base64,...`` of an (H, W, 3) uint8 RGB image."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise GroundingError("could not encode the image as JPEG")
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def _check_coords(coords: str) -> None:
    if coords not in COORD_MODES:
        raise UserError(f"--coords {coords!r} is not one of {', '.join(COORD_MODES)}")


@dataclass(frozen=True)
class OpenAIGrounderConfig:
    """An OpenAI-compatible ``/v1/chat/completions`` endpoint serving a grounding VLM.

    Attributes:
        base_url: e.g. ``http://127.0.0.1:8000/v1`` (``/chat/completions`` is appended).
        model: served model name, e.g. ``Qwen/Qwen3-VL-8B-Instruct``.
        api_key_env: environment variable holding the API key (sent as a Bearer token;
            never printed or logged); unset → no Authorization header.
        coords: ``rel1000`` (Qwen3-VL, Qwen2-VL) or ``abs`` (Qwen2.5-VL).
        timeout_s: per-request timeout.
        retries: extra attempts after a timeout, a connection error, HTTP 429 or 5xx.
        retry_backoff_s: wait before the first retry, doubled each time.
        max_tokens: reply length limit.
        jpeg_quality: 1–100.
        max_points: candidate grasp points asked for.
        min_pixels, max_pixels: the server's resize bounds (``abs`` mode only).
    """

    base_url: str
    model: str
    api_key_env: str = "OPENAI_API_KEY"
    coords: str = "rel1000"
    timeout_s: float = 30.0
    retries: int = 2
    retry_backoff_s: float = 0.5
    max_tokens: int = 512
    jpeg_quality: int = 90
    max_points: int = 3
    min_pixels: int = MIN_PIXELS
    max_pixels: int = MAX_PIXELS

    def __post_init__(self) -> None:
        _check_coords(self.coords)
        if not self.base_url.startswith(("http://", "https://")):
            raise UserError(f"--base-url {self.base_url!r} must start with http:// or https://")
        if not self.model:
            raise UserError("--model is required for the openai backend")
        if self.timeout_s <= 0 or self.retries < 0:
            raise UserError("--timeout-s must be > 0 and --retries ≥ 0")


class _Retryable(Exception):
    """A failure worth another attempt (timeout, connection error, HTTP 429/5xx)."""


class OpenAIGrounder:
    """Grounding through an OpenAI-compatible chat-completions endpoint (urllib, no SDK)."""

    name = "openai"
    simulated_latency_s = None

    def __init__(self, config: OpenAIGrounderConfig) -> None:
        self.config = config

    @property
    def url(self) -> str:
        base = self.config.base_url.rstrip("/")
        return base if base.endswith("/chat/completions") else base + "/chat/completions"

    def request_body(self, rgb: np.ndarray, prompt: str) -> dict:
        cfg = self.config
        return {
            "model": cfg.model,
            "temperature": 0,
            "max_tokens": cfg.max_tokens,
            "messages": [{
                "role": "user",
                "content": [
                    {"type": "image_url", "image_url": {"url": jpeg_data_url(rgb,
                                                                           cfg.jpeg_quality)}},
                    {"type": "text", "text": grounding_prompt(prompt, cfg.coords,
                                                              cfg.max_points)},
                ],
            }],
        }

    def _post(self, payload: bytes) -> dict:
        headers = {"Content-Type": "application/json"}
        key = os.environ.get(self.config.api_key_env)
        if key:
            headers["Authorization"] = f"Bearer {key}"
        req = urllib.request.Request(self.url, data=payload, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=self.config.timeout_s) as resp:
                body = resp.read()
        except urllib.error.HTTPError as exc:
            message = f"HTTP {exc.code} from {self.url}"
            if exc.code == 429 or exc.code >= 500:
                raise _Retryable(message) from None
            raise GroundingError(message + f": {exc.read()[:200]!r}") from None
        except TimeoutError:
            raise _Retryable(f"no reply from {self.url} within {self.config.timeout_s:g} s"
                             ) from None
        except urllib.error.URLError as exc:
            if isinstance(exc.reason, (TimeoutError, socket.timeout)):
                raise _Retryable(f"no reply from {self.url} within "
                                 f"{self.config.timeout_s:g} s") from None
            raise _Retryable(f"endpoint {self.url} unreachable: {exc.reason}") from None
        except (ConnectionError, OSError) as exc:
            raise _Retryable(f"endpoint {self.url} unreachable: {exc}") from None
        try:
            return json.loads(body)
        except json.JSONDecodeError:
            raise GroundingError(f"endpoint {self.url} did not return JSON: {body[:200]!r}"
                                 ) from None

    def complete(self, rgb: np.ndarray, prompt: str) -> str:
        """The model's reply text (retries on timeouts, connection errors, 429 and 5xx)."""
        payload = json.dumps(self.request_body(rgb, prompt)).encode("utf-8")
        delay = self.config.retry_backoff_s
        for attempt in range(self.config.retries + 1):
            try:
                reply = self._post(payload)
                break
            except _Retryable as exc:
                if attempt == self.config.retries:
                    raise GroundingError(f"{exc} (after {attempt + 1} attempts)") from None
                LOG.warning("grounding request failed (%s); retry %d/%d in %.1f s", exc,
                            attempt + 1, self.config.retries, delay)
                time.sleep(delay)
                delay *= 2.0
        try:
            content = reply["choices"][0]["message"]["content"]
        except (KeyError, IndexError, TypeError):
            raise GroundingError(f"unexpected response shape from {self.url}: "
                                 f"{str(reply)[:200]}") from None
        if isinstance(content, list):
            content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
        if not isinstance(content, str) or not content.strip():
            raise GroundingError(f"empty reply from model {self.config.model!r}")
        return content

    def ground(self, frame: CameraFrame, prompt: str) -> Detection:
        start = time.perf_counter()
        text = self.complete(frame.rgb, prompt)
        height, width = frame.rgb.shape[:2]
        entries = parse_grounding_reply(text, (width, height), self.config.coords,
                                        self.config.min_pixels, self.config.max_pixels)
        return detection_from_entries(entries, self.name, time.perf_counter() - start,
                                      (width, height), text)


@GROUNDERS.register("openai")
def make_openai_grounder(**options) -> OpenAIGrounder:
    return OpenAIGrounder(OpenAIGrounderConfig(**options))


@dataclass(frozen=True)
class TransformersGrounderConfig:
    """A local Hugging Face VLM directory (e.g. a downloaded Qwen3-VL), loaded on first use.

    Attributes:
        model_path: folder with config and weights (nothing is downloaded).
        coords: ``rel1000`` (Qwen3-VL, Qwen2-VL) or ``abs`` (Qwen2.5-VL).
        device: torch device, e.g. ``cuda`` or ``cpu``.
        max_new_tokens: reply length limit.
        max_points: candidate grasp points asked for.
    """

    model_path: str | None = None
    coords: str = "rel1000"
    device: str = "cpu"
    max_new_tokens: int = 512
    max_points: int = 3

    def __post_init__(self) -> None:
        _check_coords(self.coords)


class TransformersGrounder:
    """Grounding with a local transformers VLM (greedy decoding, i.e. temperature 0)."""

    name = "transformers"
    simulated_latency_s = None

    def __init__(self, config: TransformersGrounderConfig) -> None:
        if not config.model_path:
            raise UserError("the transformers backend needs --model-path (a local VLM folder)")
        if not Path(config.model_path).is_dir():
            raise UserError(f"--model-path {config.model_path!r} is not a folder")
        self.config = config
        self._model = None
        self._processor = None

    def _load(self) -> None:
        try:
            from transformers import AutoModelForImageTextToText, AutoProcessor
        except ImportError:
            raise UserError("the transformers backend needs the 'transformers' package "
                            "(pip install transformers)") from None
        path = self.config.model_path
        self._processor = AutoProcessor.from_pretrained(path, local_files_only=True)
        self._model = AutoModelForImageTextToText.from_pretrained(
            path, local_files_only=True, torch_dtype="auto").to(self.config.device).eval()

    def ground(self, frame: CameraFrame, prompt: str) -> Detection:
        import torch
        from PIL import Image

        if self._model is None:
            self._load()
        start = time.perf_counter()
        image = Image.fromarray(frame.rgb)
        messages = [{"role": "user", "content": [
            {"type": "image"},
            {"type": "text", "text": grounding_prompt(prompt, self.config.coords,
                                                      self.config.max_points)}]}]
        chat = self._processor.apply_chat_template(messages, add_generation_prompt=True)
        inputs = self._processor(text=[chat], images=[image], return_tensors="pt")
        inputs = inputs.to(self.config.device)
        with torch.inference_mode():
            out = self._model.generate(**inputs, max_new_tokens=self.config.max_new_tokens,
                                       do_sample=False)
        text = self._processor.batch_decode(out[:, inputs["input_ids"].shape[1]:],
                                            skip_special_tokens=True)[0]
        height, width = frame.rgb.shape[:2]
        image_processor = getattr(self._processor, "image_processor", None)
        entries = parse_grounding_reply(
            text, (width, height), self.config.coords,
            int(getattr(image_processor, "min_pixels", MIN_PIXELS) or MIN_PIXELS),
            int(getattr(image_processor, "max_pixels", MAX_PIXELS) or MAX_PIXELS))
        return detection_from_entries(entries, self.name, time.perf_counter() - start,
                                      (width, height), text)


@GROUNDERS.register("transformers")
def make_transformers_grounder(**options) -> TransformersGrounder:
    return TransformersGrounder(TransformersGrounderConfig(**options))
