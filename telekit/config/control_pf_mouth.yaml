# The accumulated reading of Eq. (pf) with the claw's mouth, not a point inside the part,
# drawn onto {G} (docs/control.md, docs/eval.md "What the accumulated field needed for the
# drill"), without the approach margin while the claw holds an object. Only these keys
# differ from the shipped control.yaml; it ran with the grounding of its time:
#   telekit eval ablation --pf accumulated --config telekit/config/control_pf_mouth.yaml \
#     --grounding-config telekit/config/grounding_static.yaml ...
# Chosen on pick seeds 0-9: pick full 47/50, but it costs valve grasps (docs/eval.md).
assist:
  grasp_inset_m: 0.0                        # {G} itself, on the part's face ...
  grasp_point_tool_m: [-0.035, 0.0, 0.035]  # ... 3.5 cm inside the tips, 3.5 cm toward the finger
costs:
  world_collision:
    approach_when_holding: false
