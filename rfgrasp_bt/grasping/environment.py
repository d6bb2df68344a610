"""The grasp-training environment: seeded pybullet scenes, height maps, grasps, rewards.

Observations (``observation``) come either from :meth:`SimWorld.render_overhead` (``overhead``: a fixed
top-down camera, as VPG's training camera; the arm parks outside its view between grasps) or, as
``attempt_grasp`` sees the scene at run time, from the wrist camera (``wrist``): :data:`WRIST_VIEWS`
frames taken from reachable viewpoints looking at the RF estimate from random bearings and heights, fused
by a fresh :class:`WorkspaceMap` (what the servo's last views leave a grasp: sides facing away unseen, a
box beside the target seen from one side). Both fuse height maps with the perception module's
:class:`HeightMapFusion`. Scenes come from a family of :data:`SCENE_FAMILIES`. The grasp crosses at the
transit height and checks its candidates (:mod:`.clearance`) as ``attempt_grasp`` does. The RF tag is
located through the simulated reader (several reads fused), never from ground truth. Ground truth is read
for what the paper's simulator also told its trainer: which object was lifted (for the reward and the
success statistics). A lifted object is carried to the set-aside area and released by the arm itself, so
the next observation shows the scene as the robot left it. A scene ends when the target is lifted, after
``max_attempts`` attempts, or (colour attention) when no green is in view. A grasp during which the arm
struck something other than what it grasps (the simulator's ``collisions`` metric: a finger on a box
wall, the palm on a divider) scores no reward: a real arm would have hit the box.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import GraspingConfig
from ..interfaces import TagEstimate
from ..motion import GRIPPER_OPEN, GraspOutcome, GraspPrimitive, top_down_pose
from ..motion.links import without_arm
from ..perception.heightmap import HeightMapFusion, HeightMaps
from .clearance import feasibility, pushed_grasp_clear, transit_height
from .observation import AttentionCrop, color_attention, rf_attention
from .policy import GraspDecision
from .rewards import grasp_reward
from .scenes import scene_for
from .verification import fuse_with_scatter

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["PARK_JOINTS", "OBSERVATIONS", "WRIST_VIEWS", "AttemptResult", "GraspEnvironment"]

#: Arm folded up over its base: out of the overhead camera's view of the training area.
PARK_JOINTS = np.array([0.0, -1.5708, 0.0, -1.5708, 0.0, 0.0])
LIFT_HEIGHT = 0.05
OBSERVATIONS = ("overhead", "wrist")
#: Wrist-camera frames fused into one observation (the servo's last views before a grasp).
WRIST_VIEWS = 2


@dataclass
class AttemptResult:
    reward: float
    lifted: str | None  # name of the lifted object, None when nothing was lifted
    target_lifted: bool
    on_target: bool  # the lifted object rested on or against the target (counts as a good grasp)
    outcome: GraspOutcome
    collisions: int = 0  # contacts that began during the grasp outside it (see the module docstring)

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
        scenes: str = "piles",
        observation: str = "overhead",
    ) -> None:
        if attention not in ("rf", "color"):
            raise ValueError(f"attention must be 'rf' or 'color', got {attention!r}")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {', '.join(OBSERVATIONS)}, got {observation!r}")
        self.attention = attention
        self.scenes = scenes
        self.observation = observation
        self.target_epc = ""
        self._views = np.random.default_rng(0)  # reseeded per scene by reset()
        self.config = config
        self.max_attempts = max_attempts
        self.overhead_size = overhead_size
        self.rf_reads = rf_reads
        self.world: Any = None
        self.attempts = 0
        self.done = True
        self.tag: TagEstimate | None = None
        self.heightmaps: HeightMaps | None = None
        #: What motions must clear (the wrist map's cautious_heightmaps; the overhead maps themselves).
        self.clearance_maps: HeightMaps | None = None

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None

    def reset(self, scene_seed: int) -> None:
        from ..sim.world import load_world  # the simulator is needed only to train and evaluate

        self.close()
        scene = scene_for(self.scenes, scene_seed)
        self.target_epc = str(scene["targets"][0])
        self.world = load_world(scene, seed=scene_seed)
        self._views = np.random.default_rng([scene_seed, 11])
        self.attempts = 0
        self.done = False
        self._move_joints(PARK_JOINTS)

    # Observation ----------------------------------------------------------------------------------

    def locate_tag(self) -> TagEstimate | None:
        epc = self.target_epc
        reads = [e for e in (self.world.rfid.locate(epc) for _ in range(self.rf_reads)) if e is not None]
        if not reads:
            return None
        fused = fuse_with_scatter(reads)
        return TagEstimate(epc, fused.position, fused.covariance, self.world.sim_time, reads[-1].antennas_used)

    def observe(self) -> AttentionCrop | None:
        """The attention crop of the current scene, or None when there is nothing to attend to."""
        self.tag = self.locate_tag()
        if self.observation == "wrist":
            self.heightmaps, self.clearance_maps = self._wrist_heightmaps()
        else:
            fusion = HeightMapFusion(resolution=self.config.heightmap_resolution)
            fusion.integrate(self.world.render_overhead(*self.overhead_size))
            self.heightmaps = self.clearance_maps = fusion.maps()
        if self.attention == "color":
            return color_attention(self.heightmaps, self.config)
        return None if self.tag is None else rf_attention(self.heightmaps, self.tag, self.config)

    def _wrist_heightmaps(self) -> tuple[HeightMaps, HeightMaps]:
        """Height maps fused from wrist-camera frames looking at the RF estimate (see the module docstring),
        and their cautious version (what motions clear); without an estimate, the one frame from wherever
        the arm is."""
        from ..perception.workspace_map import WorkspaceMap
        from ..planning.seed import look_at_viewpoint

        robot = self.world.robot
        workspace_map = WorkspaceMap(heightmap_resolution=self.config.heightmap_resolution)
        views, draws = 0, 0
        while self.tag is not None and views < WRIST_VIEWS and draws < 6 * WRIST_VIEWS:
            draws += 1
            turn = float(self._views.uniform(-np.pi, np.pi))
            standoff, lean = float(self._views.uniform(0.28, 0.42)), float(self._views.uniform(0.0, 0.8))
            camera = look_at_viewpoint(self.tag.position, robot.camera_pose(), standoff, lean, robot.base_pose, turn)
            tool = camera @ np.linalg.inv(robot.arm.flange_to_camera) @ robot.arm.flange_to_tool
            q = robot.solve_ik(tool)
            if camera[2, 3] < 0.15 or q is None:
                continue
            self._move_joints(q)
            workspace_map.integrate(without_arm(self.world.camera.capture(), self.world.robot))
            views += 1
        if views == 0:  # no estimate, or nothing reachable looks at it
            workspace_map.integrate(without_arm(self.world.camera.capture(), self.world.robot))
        return workspace_map.heightmaps(), workspace_map.cautious_heightmaps()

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
        target = self.world.ground_truth.object_of(self.target_epc)
        t, o = poses[target][:3, 3], poses[name][:3, 3]
        reach = 0.5 * sum(float(np.hypot(*self.world.specs[n].extents[:2])) for n in (target, name))
        return bool(np.hypot(*(o[:2] - t[:2])) < reach and o[2] > t[2] + 0.005)

    def feasible(self) -> Callable[[GraspDecision], bool]:
        """The run-time skill's check of a grasp candidate, on the last observation's height maps."""
        assert self.clearance_maps is not None, "observe() before feasible()"
        return feasibility(self.clearance_maps, self.world.robot, seen=self.heightmaps)

    def execute(self, decision: GraspDecision) -> AttemptResult:
        """Run one grasp to completion (physics ticks inside), score it, clear the lifted object."""
        world, truth = self.world, self.world.ground_truth
        before = truth.object_poses()
        collisions_before = world.metrics()["collisions"]
        assert self.clearance_maps is not None, "observe() before execute()"
        tool_xy = world.robot.tool_pose()[:2, 3]
        primitive = GraspPrimitive(
            world.robot,
            decision.position,
            decision.yaw,
            world.control_period,
            transit_height=transit_height(self.clearance_maps, tool_xy, decision.position),
            pushed_clear=pushed_grasp_clear(self.clearance_maps, seen=self.heightmaps),
        )
        while primitive.tick():
            world.step()
        outcome = primitive.outcome
        assert outcome is not None
        collisions = int(world.metrics()["collisions"] - collisions_before)
        after = truth.object_poses()
        held = set(truth.held_objects())
        lifted = [n for n in held if n in after and after[n][2, 3] - before[n][2, 3] >= LIFT_HEIGHT]
        target = truth.object_of(self.target_epc)
        name = target if target in lifted else (lifted[0] if lifted else None)
        tag_position = self.tag.position if self.tag is not None else truth.tag_position(self.target_epc)
        reward = grasp_reward(name == target, name is not None, tag_position, decision.position, self.config)
        if collisions:
            reward = 0.0
        on_target = name is not None and name != target and self._resting_on_target(name, before)
        self.attempts += 1
        if name is not None:
            self._set_aside(outcome.yaw)
        else:
            world.robot.command_gripper(GRIPPER_OPEN)
        self._move_joints(PARK_JOINTS)
        self.done = name == target or self.attempts >= self.max_attempts
        return AttemptResult(reward, name, name == target, on_target, outcome, collisions)
