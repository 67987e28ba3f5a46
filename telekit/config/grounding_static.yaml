# The grounding defaults before 2026-12-18 (docs/eval.md, "The defaults before
# 2026-12-18"): {G} stays where it latched unless the target's silhouette in the hand camera
# moves and four measurements agree on a move of more than 4 cm, and a carried drill is not
# held in the map. Only these keys differ from PipelineConfig's defaults; use it with
# control_static.yaml:
#   telekit eval ablation --pf static --config telekit/config/control_static.yaml \
#     --grounding-config telekit/config/grounding_static.yaml ...
motion_test: silhouette     # a hand mask's reference points need only re-project inside it
latch:
  move_threshold_m: 0.04    # re-latch after 4 agreeing measurements more than 4 cm off
hold_target_in_claw: false  # a carried drill that the masks lose is fused into the map
