"""Potential-field shared-control assistance (the paper's Eq. (pf)).

Two readings of the equation are implemented:

- ``potential_field`` (the default, ``assist.accumulate: false``): Eq. (pf) as one static
  blend of the operator's reference, removing ``k_att`` of the offset to {G}.
- ``AccumulatedField`` (``assist.accumulate: true``): Eq. (pf) applied at every control cycle
  to the reference the controller tracks, so that, as the paper describes, "the tracked
  reference is drawn smoothly toward {G} as long as the operator holds the end-effector
  within d_a, producing a stable and progressively tightening approach", in which the gripper
  tip converges onto {G} while the operator's command remains offset (Fig. 1). The operator's
  own motion passes through in full at every cycle, and the activation is measured from their
  command.

docs/control.md compares the two; docs/eval.md gives the ablation numbers of each.
"""

from __future__ import annotations

import numpy as np

from telekit.control.config import AssistConfig

__all__ = ["potential_field", "AccumulatedField"]


def _inside(p_reference_body_m: np.ndarray, p_grasp_body_m: np.ndarray | None,
            config: AssistConfig) -> bool:
    return p_grasp_body_m is not None and \
        float(np.linalg.norm(p_grasp_body_m - p_reference_body_m)) <= config.activation_radius_m


def potential_field(p_reference_body_m: np.ndarray, p_grasp_body_m: np.ndarray | None,
                    config: AssistConfig | None = None) -> np.ndarray:
    """Eq. (pf): p_t' = p_t + k_att (p_G − p_t) if ‖p_G − p_t‖ ≤ d_a, else p_t.

    Attractive only; the distance is measured from the operator's reference p_t (not from the
    end-effector), so the assist engages where the operator aims. With no grasp frame
    (``p_grasp_body_m`` None) the reference passes through unchanged. Both in the body frame.
    """
    config = config or AssistConfig()
    p_t = np.asarray(p_reference_body_m, dtype=float)
    if _inside(p_t, p_grasp_body_m, config):
        return p_t + config.k_att * (np.asarray(p_grasp_body_m, dtype=float) - p_t)
    return p_t.copy()


class AccumulatedField:
    """Eq. (pf) applied every control cycle to the tracked reference p_t' = p_t + c_t.

    The assist offset c (body frame, metres) follows, each cycle,

    - inside d_a of {G} (measured from the operator's p_t), claw open:
      c_t = c_{t-1} + k_att (p_G − (p_t + c_{t-1})), i.e. Eq. (pf) applied to the reference the
      operator's motion has just moved; held still, p_t' converges onto p_G geometrically;
    - claw closed (grasping, holding, turning, carrying): c is held, so the held object is
      not pulled back toward the operator's offset command and the operator's motion moves it
      one to one;
    - after the claw has closed inside d_a, the field stays held until the operator's command
      leaves d_a (after a release, the claw backs away with the operator's hand instead of
      being drawn back onto the object);
    - outside d_a, or without {G} (grounding lost): c_t = (1 − k_att) c_{t-1}: the reference
      returns smoothly to the operator's command, which keeps authority.

    With ``k_att`` 0 the reference is the operator's command exactly.
    """

    def __init__(self, config: AssistConfig | None = None) -> None:
        self.config = config or AssistConfig()
        self.offset_body_m = np.zeros(3)
        self._engaged = True

    def reset(self) -> None:
        """Forget the offset (e.g. on a mode switch)."""
        self.offset_body_m = np.zeros(3)
        self._engaged = True

    def step(self, p_reference_body_m: np.ndarray, p_grasp_body_m: np.ndarray | None,
             claw_open: bool) -> np.ndarray:
        """One control cycle: returns p_t' for the operator's p_t and {G} (body frame)."""
        k = self.config.k_att
        p_t = np.asarray(p_reference_body_m, dtype=float)
        if not _inside(p_t, p_grasp_body_m, self.config):
            self.offset_body_m = (1.0 - k) * self.offset_body_m
            self._engaged = True
        elif not claw_open:
            self._engaged = False
        elif self._engaged:
            self.offset_body_m = self.offset_body_m + k * (
                np.asarray(p_grasp_body_m, dtype=float) - p_t - self.offset_body_m)
        return p_t + self.offset_body_m
