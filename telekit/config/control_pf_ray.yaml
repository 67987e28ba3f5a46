# The grasp point inside the part along the grounding ray (docs/control.md, docs/eval.md "One
# setting for both targets") without the approach margin while the claw holds an object: the
# setting of docs/ablation_pf_ray_full50.json. Only these keys differ from the shipped
# control.yaml; it ran with the grounding of its time:
#   telekit eval ablation --pf accumulated --config telekit/config/control_pf_ray.yaml \
#     --grounding-config telekit/config/grounding_static.yaml ...
costs:
  world_collision:
    approach_when_holding: false
