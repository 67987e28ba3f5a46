# control_pf_ray.yaml (the accumulated reading of Eq. (pf), the grasp point 2 cm inside the part
# along the grounding ray, in the claw's mouth) plus one key: the claw keeps the approach's
# world-collision margin while it is closed and just after it opens, so that a carried drill
# can be set down on the place box (docs/control.md; docs/eval.md "{G} that follows a pushed
# drill"). Use it with the grounding file that lets {G} follow a pushed drill:
#   telekit eval ablation --pf accumulated --config telekit/config/control_pf_ray_hold.yaml \
#     --grounding-config telekit/config/grounding_follow.yaml ...
assist:
  grasp_inset_m: 0.02       # the grasp point 2 cm behind {G} along {G}'s z axis
  grasp_point_tool_m: [-0.01, 0.0, 0.023]  # ... 1 cm inside the tips, 2.3 cm toward the finger
  funnel_standoff_m: 0.10   # stand back along the approach axis while off the approach line ...
  funnel_slope: 3.0         # ... by 3 x the lateral offset
  max_draw_speed_m_s: 0.1   # the field moves the reference at most this fast
  max_roll_error_rad: 0.2   # and only once the claw is turned for the grasp
costs:
  world_collision:
    approach_when_closed: true  # eta = approach_activation_m (0.05) while closed and just after
