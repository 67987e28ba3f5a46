"""telekit: open-vocabulary shared-autonomy teleoperation of a robot arm.

Data flow (one module per stage, see README):
operator/ → grounding/ → mapping/ → control/ → robot/ (SimRobot in sim/, SpotRobot via bosdyn).

Conventions used everywhere:
- Units are SI: metres, radians, seconds. Names carry them where ambiguous (``depth_m``).
- Poses are 4×4 homogeneous matrices named ``a_T_b`` (pose of frame b in frame a), so that
  ``world_T_ee = world_T_body @ body_T_ee`` chains.
- Quaternions are ``[x, y, z, w]`` (scipy, pybullet and TUM order); conversions live in
  :mod:`telekit.geometry.transforms`.
- Camera frames are optical frames: x right, y down, z forward.
"""

__all__ = ["__version__"]
__version__ = "0.1.0"
