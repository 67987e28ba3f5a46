"""Parse what grounding VLMs really reply and convert it to original-image pixels.

Qwen3-VL / Qwen2-VL answer with coordinates relative to 0–1000 (``rel1000``); Qwen2.5-VL with
absolute pixels of its resized input (``abs``), whose sides are multiples of 28 chosen by
:func:`smart_resize`. Replies are a JSON list or object, often inside a ```json fence, and long
ones may be cut off mid-list: :func:`extract_json` repairs them to the last complete entry.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np

from telekit.grounding.detection import Detection, GroundingError

__all__ = [
    "COORD_MODES",
    "ReplyEntry",
    "smart_resize",
    "extract_json",
    "parse_grounding_reply",
    "detection_from_entries",
    "MIN_PIXELS",
    "MAX_PIXELS",
]

COORD_MODES = ("rel1000", "abs")
#: qwen-vl-utils defaults of the resized model input (pixels).
MIN_PIXELS = 4 * 28 * 28
MAX_PIXELS = 16384 * 28 * 28

_BOX_KEYS = ("bbox_2d", "bbox", "box_2d", "box")
_POINT_KEYS = ("point_2d", "points_2d", "point", "points", "grasp_points", "affordance_points")
_SCORE_KEYS = ("score", "confidence", "conf")
_TRAILING_COMMA = re.compile(r",\s*([\]}])")
_FENCE = re.compile(r"```(?:json|JSON)?\s*\n?(.*?)(?:```|\Z)", re.DOTALL)


@dataclass(frozen=True)
class ReplyEntry:
    """One parsed entry, in original-image pixels."""

    label: str
    score: float | None
    bbox_px: np.ndarray | None
    points_px: np.ndarray


def smart_resize(height: int, width: int, factor: int = 28, min_pixels: int = MIN_PIXELS,
                 max_pixels: int = MAX_PIXELS) -> tuple[int, int]:
    """Qwen2.5-VL's input size (height, width): sides rounded to multiples of ``factor`` with
    the pixel count kept in [min_pixels, max_pixels] (the rule of qwen-vl-utils)."""
    if min(height, width) <= 0 or max(height, width) / min(height, width) > 200:
        raise GroundingError(f"image of {width}×{height} px cannot be resized for the model")
    h_bar = max(factor, round(height / factor) * factor)
    w_bar = max(factor, round(width / factor) * factor)
    if h_bar * w_bar > max_pixels:
        beta = math.sqrt(height * width / max_pixels)
        h_bar = max(factor, math.floor(height / beta / factor) * factor)
        w_bar = max(factor, math.floor(width / beta / factor) * factor)
    elif h_bar * w_bar < min_pixels:
        beta = math.sqrt(min_pixels / (height * width))
        h_bar = math.ceil(height * beta / factor) * factor
        w_bar = math.ceil(width * beta / factor) * factor
    return h_bar, w_bar


def _json_region(text: str) -> str:
    fenced = _FENCE.search(text)
    body = fenced.group(1) if fenced else text
    starts = [i for i in (body.find("["), body.find("{")) if i >= 0]
    if not starts:
        raise GroundingError(f"reply holds no JSON: {text[:200]!r}")
    return body[min(starts):]


def _repair_truncated(body: str) -> str:
    """Cut a truncated JSON text after its last complete top-level entry and close it."""
    stack: list[str] = []
    in_string = escaped = False
    top_cut = any_cut = None
    for i, ch in enumerate(body):
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
            continue
        if ch == '"':
            in_string = True
        elif ch in "[{":
            stack.append("]" if ch == "[" else "}")
        elif ch in "]}":
            if not stack or stack[-1] != ch:
                break
            stack.pop()
            if not stack:
                return body[: i + 1]
            closing = "".join(reversed(stack))
            any_cut = body[: i + 1] + closing
            if len(stack) == 1 and body[0] == "[":
                top_cut = any_cut
    if body[0] == "[":
        if top_cut is None:
            raise GroundingError("reply was cut off before its first complete entry")
        return top_cut
    if any_cut is None:
        raise GroundingError("reply was cut off before any complete value")
    return any_cut


def extract_json(text: str) -> object:
    """The JSON value of a reply: fenced or bare, trailing commas dropped, repaired if cut
    off mid-list."""
    if not text or not text.strip():
        raise GroundingError("empty reply from the grounding model")
    body = _TRAILING_COMMA.sub(r"\1", _json_region(text.strip()).rstrip())
    try:
        return json.loads(body)
    except json.JSONDecodeError:
        body = _repair_truncated(body)
    try:
        return json.loads(body)
    except json.JSONDecodeError as exc:
        raise GroundingError(f"reply is not valid JSON ({exc.msg}): {text[:200]!r}") from None


def _entries(value: object) -> list[dict]:
    if isinstance(value, dict):
        if any(k in value for k in _BOX_KEYS + _POINT_KEYS):
            return [value]
        nested = [v for v in value.values() if isinstance(v, list)]
        return [e for v in nested for e in v if isinstance(e, dict)]
    if isinstance(value, list):
        if len(value) and all(isinstance(v, (int, float)) for v in value) and len(value) in (2, 4):
            key = "bbox_2d" if len(value) == 4 else "point_2d"
            return [{key: value}]
        return [e for e in value if isinstance(e, dict)]
    return []


def _numbers(value: object, n: int) -> np.ndarray | None:
    arr = np.asarray(value, dtype=float) if isinstance(value, (list, tuple)) else None
    if arr is None or arr.size == 0 or arr.size % n or not np.all(np.isfinite(arr)):
        return None
    return arr.reshape(-1, n)


def parse_grounding_reply(text: str, image_size_px: tuple[int, int], coords: str = "rel1000",
                          min_pixels: int = MIN_PIXELS, max_pixels: int = MAX_PIXELS
                          ) -> list[ReplyEntry]:
    """Entries of a grounding reply with boxes and points in original-image pixels.

    Args:
        text: the model's reply.
        image_size_px: (width, height) of the image that was sent.
        coords: ``rel1000`` (0–1000 relative) or ``abs`` (pixels of the smart-resized input).
    Raises:
        GroundingError: empty, non-JSON, or no entry with a box or a point.
    """
    if coords not in COORD_MODES:
        raise GroundingError(f"unknown coordinate mode {coords!r}; valid: {', '.join(COORD_MODES)}")
    width, height = image_size_px
    if coords == "rel1000":
        scale = np.array([width / 1000.0, height / 1000.0])
    else:
        h_in, w_in = smart_resize(height, width, min_pixels=min_pixels, max_pixels=max_pixels)
        scale = np.array([width / w_in, height / h_in])
    limit = np.array([width - 1.0, height - 1.0])
    parsed = []
    for entry in _entries(extract_json(text)):
        box = next((b for b in (_numbers(entry.get(k), 4) for k in _BOX_KEYS) if b is not None),
                   None)
        points = [p for p in (_numbers(entry.get(k), 2) for k in _POINT_KEYS) if p is not None]
        if box is None and not points:
            continue
        bbox_px = None
        if box is not None:
            corners = np.clip(box[0].reshape(2, 2) * scale, 0.0, limit)
            bbox_px = np.concatenate([corners.min(axis=0), corners.max(axis=0)])
        points_px = (np.clip(np.concatenate(points) * scale, 0.0, limit) if points
                     else np.zeros((0, 2)))
        score = next((float(entry[k]) for k in _SCORE_KEYS
                      if isinstance(entry.get(k), (int, float))), None)
        label = entry.get("label", entry.get("name", ""))
        parsed.append(ReplyEntry(str(label), score, bbox_px, points_px))
    if not parsed:
        raise GroundingError(f"nothing found: the reply has no box or point: {text[:200]!r}")
    return parsed


def detection_from_entries(entries: list[ReplyEntry], backend: str, latency_s: float,
                           image_size_px: tuple[int, int], raw_reply: str = "") -> Detection:
    """Merge parsed entries into one detection of the queried object.

    The object is the best-scored entry with a box (the first one on ties or without scores;
    a point-only reply gives a box-less detection). Its candidate points are its own points,
    then those of point-only entries that fall inside its box.
    """
    boxed = [e for e in entries if e.bbox_px is not None]
    main = max(boxed, key=lambda e: -1.0 if e.score is None else e.score) if boxed else entries[0]
    extra = [e.points_px for e in entries if e.bbox_px is None and e is not main]
    points = np.concatenate([main.points_px, *extra]) if extra else main.points_px
    if main.bbox_px is not None and len(points):
        x1, y1, x2, y2 = main.bbox_px
        inside = ((points[:, 0] >= x1) & (points[:, 0] <= x2)
                  & (points[:, 1] >= y1) & (points[:, 1] <= y2))
        own = np.zeros(len(points), dtype=bool)
        own[: len(main.points_px)] = True
        points = points[own | inside]
    score = 1.0 if main.score is None else float(np.clip(main.score, 0.0, 1.0))
    return Detection(main.label, score, main.bbox_px, points, backend, latency_s, image_size_px,
                     raw_reply)
