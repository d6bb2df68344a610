"""The paper's parameters, each in one place with the paper's value as its default.

Every module that needs one of these takes the dataclass (or a field of it) as an argument, so a
tree parameter, a CLI ``--set`` or a benchmark can override it without touching code.
References are to Boroushaki et al., "Robotic Grasping of Fully-Occluded Objects using RF
Perception" (ICRA 2021).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Workspace", "ServoingConfig", "GraspingConfig", "TaskLimits", "WORKSPACE"]


@dataclass(frozen=True)
class Workspace:
    """The table the robot searches (Sec. VI: 0.8 m x 1.2 m), in the world frame of ``interfaces``."""

    x_range: tuple[float, float] = (-0.4, 0.4)
    y_range: tuple[float, float] = (-0.6, 0.6)
    z_range: tuple[float, float] = (0.0, 0.30)
    #: Robot base on a pedestal set into the table; the RF reader sits at table level,
    #: 16 cm below the base (Sec. VI).
    robot_base: tuple[float, float, float] = (-0.10, 0.0, 0.16)
    #: The pedestal: a cylinder from the table top up to the robot base.
    pedestal_radius: float = 0.08
    #: The UR DH zero pose points the arm along the base's -x; a yaw of pi points it over the table.
    robot_base_yaw: float = math.pi

    def base_pose(self) -> np.ndarray:
        """World pose (4x4) of the robot base frame (DH frame 0)."""
        c, s = math.cos(self.robot_base_yaw), math.sin(self.robot_base_yaw)
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = self.robot_base
        return T

    @property
    def size(self) -> tuple[float, float, float]:
        return (
            self.x_range[1] - self.x_range[0],
            self.y_range[1] - self.y_range[0],
            self.z_range[1] - self.z_range[0],
        )


WORKSPACE = Workspace()


@dataclass(frozen=True)
class ServoingConfig:
    """RF-visual servoing (Sec. IV)."""

    #: Termination, eq. (2): trace(Sigma^1) below this (m^2).
    rho_sigma: float = 0.005
    #: Termination, eq. (2): visible fraction of the tag's vicinity above this.
    rho_v: float = 0.1
    #: The vicinity nu(p): a box centred on the tag (x, y, z extent, m).
    vicinity: tuple[float, float, float] = (0.05, 0.05, 0.10)
    #: Exploration budget (Sec. VI, completion metric): travelled distance in metres.
    exploration_budget: float = 5.0
    #: Baseline switches to grasping when more than this many green pixels are seen (Sec. VI).
    baseline_green_pixels: int = 100


@dataclass(frozen=True)
class GraspingConfig:
    """RF-visual grasping (Sec. V)."""

    rotations: int = 16
    #: RF crop: a square around the tag (m).
    crop_size: float = 0.11
    #: Reward: varrho / ||p - g|| for another item (m).
    varrho: float = 0.007
    discount: float = 0.2
    learning_rate: float = 1e-4
    momentum: float = 0.9
    weight_decay: float = 2.0**-5
    #: Heightmap resolution (m/px).
    heightmap_resolution: float = 0.002


@dataclass(frozen=True)
class TaskLimits:
    """Completion limits of the evaluation (Sec. VI)."""

    max_grasp_attempts: int = 10
    exploration_budget: float = 5.0
