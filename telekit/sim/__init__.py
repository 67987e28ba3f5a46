"""PyBullet testbed: the Spot-style robot, the industrial scenes and simulation-only services."""
