"""Collision-aware MPPI, potential-field assistance and the shared/autonomous modes.

The teleoperation loop uses :class:`ArmController` (see its module docstring); the parts are
``kinematics`` (batched torch FK), ``distance`` (trilinear ESDF queries), ``costs``,
``rollout``, ``mppi`` (the solver), ``assist`` (Eq. (pf)) and ``config``.
"""

from telekit.control.assist import potential_field
from telekit.control.config import ControllerConfig, load_controller_config
from telekit.control.controller import MODES, ArmController, ControlOutput

__all__ = ["ArmController", "ControlOutput", "ControllerConfig", "MODES",
           "load_controller_config", "potential_field"]
