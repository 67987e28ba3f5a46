"""Open-vocabulary grounding, multi-camera mask tracking and the world-latched grasp frame."""
