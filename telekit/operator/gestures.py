"""Hand gestures from the 21 hand landmarks, debounced into gripper events and mode changes.

No gesture-model file ships offline, so gestures are geometric: a finger is extended when its
tip lies farther from the wrist than its PIP joint by ``extended_ratio``. This is rotation- and
scale-invariant; it runs on MediaPipe's metric 3D hand landmarks when present (robust to a hand
pointing at the camera) and on the 2D pixels otherwise.

    open_palm    index, middle, ring and pinky extended          → event "gripper_open"
    closed_fist  none of them extended, thumb folded             → event "gripper_close"
                 (in autonomous mode: event "execute", start the autonomous grasp)
    one          only the index finger extended                  → mode "shared"
    two          index and middle extended, ring and pinky folded → mode "autonomous"
    none         anything else, or no hand

The protocol is the paper's: two fingers enter autonomous mode, a closed fist then starts the
execution, an open palm releases the gripper in either mode, one finger returns to shared control.
Gripper events fire only when the gripper state changes; a confirmed gesture fires once.
"""

# Frozen config dataclasses are immutable, so their instances are safe defaults.
# ruff: noqa: B008

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telekit.errors import UserError
from telekit.operator.config import GestureConfig
from telekit.operator.landmarks import HAND

__all__ = ["GESTURES", "MODES", "finger_extended", "classify_gesture", "GestureState",
           "GestureInterpreter"]

GESTURES = ("open_palm", "closed_fist", "one", "two", "none")
MODES = ("shared", "autonomous")
_FINGERS = (HAND.INDEX, HAND.MIDDLE, HAND.RING, HAND.PINKY)


def finger_extended(hand: np.ndarray, finger: tuple[int, int, int, int], ratio: float) -> bool:
    """Tip farther from the wrist than the PIP joint (× ratio)."""
    wrist = hand[HAND.WRIST]
    tip = np.linalg.norm(hand[finger[3]] - wrist)
    pip = np.linalg.norm(hand[finger[1]] - wrist)
    return bool(tip > ratio * pip)


def _thumb_extended(hand: np.ndarray, ratio: float) -> bool:
    """Thumb tip farther from the pinky MCP than the thumb's IP joint (× ratio)."""
    base = hand[HAND.PINKY_MCP]
    tip = np.linalg.norm(hand[HAND.THUMB[3]] - base)
    ip = np.linalg.norm(hand[HAND.THUMB[2]] - base)
    return bool(tip > ratio * ip)


def classify_gesture(hand: np.ndarray | None, ratio: float = 1.15) -> str:
    """One frame's gesture (one of ``GESTURES``) from (21, 2) pixel or (21, 3) metric hand landmarks
    (None → none)."""
    if hand is None:
        return "none"
    extended = [finger_extended(hand, f, ratio) for f in _FINGERS]
    if all(extended):
        return "open_palm"
    if not any(extended):
        return "none" if _thumb_extended(hand, ratio) else "closed_fist"
    if extended == [True, False, False, False]:
        return "one"
    if extended == [True, True, False, False]:
        return "two"
    return "none"


@dataclass(frozen=True)
class GestureState:
    """Debounced output of one frame.

    Attributes:
        raw: this frame's classification.
        gesture: the debounced gesture.
        mode: "shared" or "autonomous".
        gripper: "open" or "closed" (last commanded).
        events: what happened on this frame: "gripper_open", "gripper_close", "execute"
            (closed fist in autonomous mode), "mode_shared", "mode_autonomous".
        pending: a gesture seen on this frame but not yet confirmed by the debounce.
    """

    raw: str
    gesture: str
    mode: str
    gripper: str
    events: tuple[str, ...]
    pending: str | None


class GestureInterpreter:
    """Debounce over consecutive frames and turn confirmed gestures into events."""

    def __init__(self, config: GestureConfig = GestureConfig()) -> None:
        if config.initial_mode not in MODES:
            raise UserError(f"gestures.initial_mode {config.initial_mode!r}: must be one of "
                            f"{MODES}")
        self.config = config
        self.mode = config.initial_mode
        self.gripper = "open"
        self.gesture = "none"
        self._candidate = "none"
        self._count = 0

    def update(self, hand: np.ndarray | None) -> GestureState:
        raw = classify_gesture(hand, self.config.extended_ratio)
        if raw == self._candidate:
            self._count += 1
        else:
            self._candidate, self._count = raw, 1
        events: list[str] = []
        if raw != self.gesture and self._count >= self.config.debounce_frames:
            self.gesture = raw
            events = self._events(raw)
        pending = raw if raw != self.gesture else None
        return GestureState(raw=raw, gesture=self.gesture, mode=self.mode, gripper=self.gripper,
                            events=tuple(events), pending=pending)

    def set_gripper(self, state: str) -> None:
        """Record a claw state that the robot set by itself (its autonomous grasp closed the
        claw), so that the next Open Palm releases it."""
        if state not in ("open", "closed"):
            raise ValueError(f"gripper state {state!r}: must be 'open' or 'closed'")
        self.gripper = state

    def _events(self, gesture: str) -> list[str]:
        if gesture == "open_palm" and self.gripper != "open":
            self.gripper = "open"
            return ["gripper_open"]
        if gesture == "closed_fist" and self.mode == "autonomous":
            return ["execute"]
        if gesture == "closed_fist" and self.gripper != "closed":
            self.gripper = "closed"
            return ["gripper_close"]
        new_mode = {"one": "shared", "two": "autonomous"}.get(gesture)
        if new_mode is not None and new_mode != self.mode:
            self.mode = new_mode
            return [f"mode_{new_mode}"]
        return []
