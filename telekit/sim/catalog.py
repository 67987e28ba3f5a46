"""What the simulator tells simulation-only components about the scene's objects.

Segmentation images of the simulator (``CameraFrame.segmentation``) hold *object ids* from this
catalog (−1 = background, 0 = the robot itself), not raw pybullet ids. Simulated stand-ins
(the ``sim`` grounding backend and mask tracker) read object descriptions and affordance points
from here; they never learn which object a task wants.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["SceneObjectInfo", "SceneCatalog", "ROBOT_OBJECT_ID", "BACKGROUND_ID"]

ROBOT_OBJECT_ID = 0
BACKGROUND_ID = -1


@dataclass(frozen=True)
class SceneObjectInfo:
    """One named object of a scene.

    Attributes:
        object_id: value of this object's pixels in segmentation images (≥ 1).
        name: unique name in the scene, e.g. ``"wheel_valve"``.
        description: free text a person would use, e.g. ``"red hand wheel valve"``.
        role: ``"target"`` (a candidate to manipulate), ``"structure"`` or ``"obstacle"``.
    """

    object_id: int
    name: str
    description: str
    role: str


class SceneCatalog(Protocol):
    """Scene knowledge that simulation-only components may use."""

    objects: tuple[SceneObjectInfo, ...]

    def affordance_points_world_m(self, object_id: int) -> np.ndarray:
        """(K, 3) current world positions of the object's graspable points (e.g. the valve rim
        top, the drill handle); empty (0, 3) for objects without any."""
        ...

    def object_position_world_m(self, object_id: int) -> np.ndarray:
        """(3,) current world position of the object's reference point."""
        ...
