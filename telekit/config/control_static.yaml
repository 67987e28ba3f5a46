# The controller defaults before 2026-12-18 (docs/eval.md, "The defaults before
# 2026-12-18"): the potential field without the grasp point inside the part, the approach
# funnel or the draw limits, and the world-collision margin back at 10 cm while the claw
# holds an object. Only these keys differ from the shipped control.yaml. With
# grounding_static.yaml and --pf static it reproduces the earlier Table I
# (docs/ablation_static.json):
#   telekit eval ablation --pf static --config telekit/config/control_static.yaml \
#     --grounding-config telekit/config/grounding_static.yaml ...
assist:
  accumulate: false         # the static reading (the CLI's --pf decides there)
  grasp_inset_m: 0.0
  grasp_point_tool_m: [0.0, 0.0, 0.0]
  funnel_standoff_m: 0.0
  funnel_slope: 2.0
  max_draw_speed_m_s: .inf
  max_roll_error_rad: .inf
costs:
  world_collision:
    approach_when_holding: false
