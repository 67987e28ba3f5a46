"""``telekit teleop --spot``: the same teleoperation loop on a real Spot (or its offline
synthetic stand-in), on the wall clock.

Differences from simulation are only in what is plugged in: a SpotRobot behind the Robot
interface, a live operator camera, a VLM endpoint for grounding with the weight-free
``classic`` mask trackers, a map workspace around the robot's body, and the SafetyMonitor fed
with operator, map and cycle-time updates (SpotRobot refuses to move when it trips).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from telekit.control.config import load_controller_config
from telekit.control.controller import ArmController
from telekit.grounding.detection import GroundingBackend
from telekit.grounding.pipeline import GroundingPipeline, load_grounding_config
from telekit.grounding.trackers import TRACKERS
from telekit.mapping.config import MapperConfig
from telekit.mapping.mapper import Mapper
from telekit.operator.frames import OperatorFrame
from telekit.operator.tracker import OperatorTracker
from telekit.robot.interface import CAMERA_NAMES, Robot
from telekit.robot.safety import SafetyMonitor
from telekit.teleop import CycleRecord, TeleopConfig, TeleopLog, TeleopLoop

__all__ = ["WORKSPACE_FROM_BODY_M", "run_robot_session"]

#: the mapped box relative to the body origin (min, max), metres: the arm's reach and the floor
WORKSPACE_FROM_BODY_M = (np.array([-0.5, -1.0, -0.6]), np.array([1.5, 1.0, 1.0]))


def run_robot_session(robot: Robot, safety: SafetyMonitor,
                      operator_frames: Callable[[float], OperatorFrame | None],
                      duration_s: float, prompt: str | None = None,
                      grounder: GroundingBackend | None = None,
                      advance: Callable[[float], None] = time.sleep,
                      pf: str | None = None,
                      controller_config: str | None = None,
                      grounding_config: str | None = None,
                      record: Callable[[float, dict, object], None] | None = None) -> TeleopLog:
    """Run the loop against a robot; ``advance`` waits on the robot's clock (wall time on a
    real Spot: ``SpotRobot.transport.sleep_s``); ``pf`` ("static" / "accumulated") overrides
    the controller YAML's reading of Eq. (pf) (``assist.accumulate``); ``controller_config`` is
    that YAML (None: the shipped one), ``grounding_config`` the grounding YAML (None: the
    defaults); ``record`` receives every
    perception tick (``SessionRecorder.on_perception``). Returns the loop's log."""
    body = robot.world_T_body()[:3, 3]
    lower, upper = WORKSPACE_FROM_BODY_M
    mapper = Mapper(MapperConfig(workspace_min_world_m=tuple(body + lower),
                                 workspace_max_world_m=tuple(body + upper)))
    grounding = None
    if grounder is not None and prompt:
        grounding = GroundingPipeline(grounder, {c: TRACKERS.make("classic", c)
                                                 for c in CAMERA_NAMES},
                                      load_grounding_config(grounding_config))
    config = load_controller_config(controller_config)
    if pf is not None:
        config = config.with_pf_reading(pf)
    controller = ArmController(config, model=robot.model, world_T_body=robot.world_T_body())

    def on_cycle(record: CycleRecord) -> bool:
        if record.status != "hold" and record.p_operator_body_m is not None:
            safety.operator_seen(record.stamp_s)
        safety.cycle_time(record.solve_ms / 1e3)
        return False

    def on_perception(now_s: float, frames, grid) -> None:
        if grid is not None:
            safety.map_updated(now_s)
        if record is not None:
            record(now_s, frames, grid)

    loop = TeleopLoop(robot, operator_frames, OperatorTracker(), controller,
                      TeleopConfig(prompt=prompt if grounding is not None else None),
                      advance=advance, world_T_tool=lambda: robot.world_T_link("tool"),
                      mapper=mapper, grounding=grounding, on_cycle=on_cycle,
                      on_perception=on_perception)
    return loop.run(duration_s)
