# {G} follows a target that the claw pushed (docs/grounding.md "A pushed target"). The
# shipped defaults keep {G} where it latched unless the target's silhouette in the hand
# camera moves away from where it was and four measurements agree on a move of more than
# 4 cm; a drill pushed 3-4 cm straight away from the camera keeps its silhouette, so {G}
# stayed behind. And a carried drill that the masks lose must not become an obstacle at
# the claw (hold_target_in_claw). Only these keys differ from the defaults of
# PipelineConfig; use it as
#   telekit eval ablation --grounding-config telekit/config/grounding_follow.yaml ...
#   telekit teleop --sim --task pick --grounding-config telekit/config/grounding_follow.yaml
motion_test: depth          # reference points must also meet the measured depth (1.5 cm)
latch:
  move_threshold_m: 0.015   # re-latch after 4 agreeing measurements more than 1.5 cm off
hold_target_in_claw: true   # a carried drill keeps its carve-out box, riding with the claw,
                            # and is not fused into the static map (docs/eval.md)
