# control_pf_ray.yaml, and the claw may come as near the support while it is closed as it may
# near {G} (costs.world_collision.approach_when_closed), so a carried drill can be set down
# on the place box (docs/eval.md "{G} that follows a pushed drill"). From control_pf_ray.yaml:
# The accumulated reading of Eq. (pf) with the grasp point inside the part, 2 cm behind {G}
# along the grounding camera's ray, put into the claw's mouth (docs/control.md, docs/eval.md
# "One setting for both targets"). Only these keys differ from the shipped control.yaml:
#   telekit eval ablation --pf accumulated --config telekit/config/control_pf_ray.yaml ...
assist:
  grasp_inset_m: 0.02       # the grasp point 2 cm behind {G} along {G}'s z axis
  grasp_point_tool_m: [-0.01, 0.0, 0.023]  # ... 1 cm inside the tips, 2.3 cm toward the finger
  funnel_standoff_m: 0.10   # stand back along the approach axis while off the approach line ...
  funnel_slope: 3.0         # ... by 3 x the lateral offset
  max_draw_speed_m_s: 0.1   # the field moves the reference at most this fast
  max_roll_error_rad: 0.2   # and only once the claw is turned for the grasp
costs:
  world_collision:
    approach_when_closed: true  # eta = approach_activation_m (0.05) while the claw is closed
