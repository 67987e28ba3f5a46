# The accumulated reading of Eq. (pf) with the claw's mouth, not its tips, drawn onto {G}
# (docs/control.md, docs/eval.md "What the accumulated field needed for the drill"). Only
# these keys differ from the shipped control.yaml; use it as
#   telekit eval ablation --pf accumulated --config telekit/config/control_pf_mouth.yaml ...
#   telekit teleop --sim --task pick --pf accumulated --config telekit/config/control_pf_mouth.yaml
# Chosen on pick seeds 0-9: pick full 47/50, but it costs valve grasps (docs/eval.md).
assist:
  grasp_point_tool_m: [-0.035, 0.0, 0.035]  # {G} 3.5 cm inside the tips, 3.5 cm toward the finger
  funnel_standoff_m: 0.10   # stand back along the approach axis while off the approach line ...
  funnel_slope: 3.0         # ... by 3 x the lateral offset
  max_draw_speed_m_s: 0.1   # the field moves the reference at most this fast
  max_roll_error_rad: 0.2   # and only once the claw is turned for the grasp
