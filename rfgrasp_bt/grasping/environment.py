"""The grasp-training environment: seeded pybullet scenes, overhead height maps, grasps, rewards.

Observations come from :meth:`SimWorld.render_overhead` (a fixed top-down camera, as VPG's training
camera) fused into fresh height maps with the perception module's :class:`HeightMapFusion`; the arm
parks outside that view between grasps. The RF tag is located through the simulated reader (several
reads fused), never from ground truth. Ground truth is read for what the paper's simulator also
told its trainer: which object was lifted (for the reward and the success statistics). A lifted
object is carried to the set-aside area and released by the arm itself, so the next observation
shows the scene as the robot left it. A scene ends when the target is lifted, after
``max_attempts`` attempts, or (colour attention) when no green is in view.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import GraspingConfig
from ..interfaces import TagEstimate
from ..motion import GRIPPER_OPEN, GraspOutcome, GraspPrimitive, top_down_pose
from ..perception.heightmap import HeightMapFusion, HeightMaps
from .observation import AttentionCrop, color_attention, rf_attention
from .policy import GraspDecision
from .rewards import grasp_reward
from .scenes import TARGET_EPC, grasp_scene
from .verification import fuse_with_scatter

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["PARK_JOINTS", "AttemptResult", "GraspEnvironment"]

#: Arm folded up over its base: out of the overhead camera's view of the training area.
PARK_JOINTS = np.array([0.0, -1.5708, 0.0, -1.5708, 0.0, 0.0])
LIFT_HEIGHT = 0.05


@dataclass
class AttemptResult:
    reward: float
    lifted: str | None  # name of the lifted object, None when nothing was lifted
    target_lifted: bool
    on_target: bool  # the lifted object rested on or against the target (counts as a good grasp)
    outcome: GraspOutcome

    @property
    def success(self) -> bool:
        """The evaluation's grasp success: the target, or an item on top of / against it, was lifted."""
        return self.target_lifted or self.on_target


class GraspEnvironment:
    """One scene at a time; ``reset(seed)`` builds a fresh world for a scene seed."""

    def __init__(
        self,
        attention: str,
        config: GraspingConfig = PAPER_GRASPING,
        max_attempts: int = 5,
        overhead_size: tuple[int, int] = (640, 480),
        rf_reads: int = 3,
    ) -> None:
        if attention not in ("rf", "color"):
            raise ValueError(f"attention must be 'rf' or 'color', got {attention!r}")
        self.attention = attention
        self.config = config
        self.max_attempts = max_attempts
        self.overhead_size = overhead_size
        self.rf_reads = rf_reads
        self.world: Any = None
        self.attempts = 0
        self.done = True
        self.tag: TagEstimate | None = None
        self.heightmaps: HeightMaps | None = None

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None

    def reset(self, scene_seed: int) -> None:
        from ..sim.world import load_world  # the simulator is needed only to train and evaluate

        self.close()
        self.world = load_world(grasp_scene(scene_seed), seed=scene_seed)
        self.attempts = 0
        self.done = False
        self._move_joints(PARK_JOINTS)

    # Observation ----------------------------------------------------------------------------------

    def locate_tag(self) -> TagEstimate | None:
        reads = [e for e in (self.world.rfid.locate(TARGET_EPC) for _ in range(self.rf_reads)) if e is not None]
        if not reads:
            return None
        fused = fuse_with_scatter(reads)
        return TagEstimate(TARGET_EPC, fused.position, fused.covariance, self.world.sim_time, reads[-1].antennas_used)

    def observe(self) -> AttentionCrop | None:
        """The attention crop of the current scene, or None when there is nothing to attend to."""
        fusion = HeightMapFusion(resolution=self.config.heightmap_resolution)
        fusion.integrate(self.world.render_overhead(*self.overhead_size))
        self.heightmaps = fusion.maps()
        if self.attention == "color":
            return color_attention(self.heightmaps, self.config)
        self.tag = self.locate_tag()
        return None if self.tag is None else rf_attention(self.heightmaps, self.tag, self.config)

    # Acting ---------------------------------------------------------------------------------------

    def _run(self, ticks: int) -> bool:
        for _ in range(ticks):
            self.world.step()
            if self.world.robot.motion_done():
                return True
        return False

    def _move_joints(self, q: np.ndarray, timeout: float = 6.0) -> None:
        self.world.robot.command_joints(q)
        self._run(int(timeout / self.world.control_period))

    def _set_aside(self, yaw: float) -> None:
        places = self.world.places()
        place = next((p for name, p in places.items() if "aside" in name), next(iter(places.values())))
        robot = self.world.robot
        if robot.command_tool_pose(top_down_pose(place.center + np.array([0.0, 0.0, 0.12]), yaw)):
            self._run(int(6.0 / self.world.control_period))
        robot.command_gripper(GRIPPER_OPEN)
        self._run(int(2.0 / self.world.control_period))

    def _resting_on_target(self, name: str, poses: dict[str, np.ndarray]) -> bool:
        """Whether ``name`` lay on the target before the grasp: bounding circles overlap, and it sat higher."""
        target = self.world.ground_truth.object_of(TARGET_EPC)
        t, o = poses[target][:3, 3], poses[name][:3, 3]
        reach = 0.5 * sum(float(np.hypot(*self.world.specs[n].extents[:2])) for n in (target, name))
        return bool(np.hypot(*(o[:2] - t[:2])) < reach and o[2] > t[2] + 0.005)

    def execute(self, decision: GraspDecision) -> AttemptResult:
        """Run one grasp to completion (physics ticks inside), score it, clear the lifted object."""
        world, truth = self.world, self.world.ground_truth
        before = truth.object_poses()
        primitive = GraspPrimitive(world.robot, decision.position, decision.yaw, world.control_period)
        while primitive.tick():
            world.step()
        outcome = primitive.outcome
        assert outcome is not None
        after = truth.object_poses()
        held = set(truth.held_objects())
        lifted = [n for n in held if n in after and after[n][2, 3] - before[n][2, 3] >= LIFT_HEIGHT]
        target = truth.object_of(TARGET_EPC)
        name = target if target in lifted else (lifted[0] if lifted else None)
        tag_position = self.tag.position if self.tag is not None else truth.tag_position(TARGET_EPC)
        reward = grasp_reward(name == target, name is not None, tag_position, decision.position, self.config)
        on_target = name is not None and name != target and self._resting_on_target(name, before)
        self.attempts += 1
        if name is not None:
            self._set_aside(outcome.yaw)
        else:
            world.robot.command_gripper(GRIPPER_OPEN)
        self._move_joints(PARK_JOINTS)
        self.done = name == target or self.attempts >= self.max_attempts
        return AttemptResult(reward, name, name == target, on_target, outcome)
