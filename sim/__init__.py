"""The simulated work cell: pybullet UR5e + 2F-85-like gripper + wrist RGB-D camera + RFID reader.

``load_world(scenario, seed=0, logger=NULL_LOGGER, **options) -> SimWorld`` is the entry point;
``SimWorld`` implements :class:`rfgrasp_bt.interfaces.World`. Skills never import this package.
"""

from .scenario import ScenarioSpec, load_scenario, parse_scenario
from .world import CONTROL_PERIOD, GroundTruth, SimWorld, load_world

__all__ = ["load_world", "SimWorld", "GroundTruth", "CONTROL_PERIOD", "ScenarioSpec", "load_scenario", "parse_scenario"]
