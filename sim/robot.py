"""The simulated UR5e + gripper: :class:`rfgrasp_bt.interfaces.Robot` over pybullet motors.

Commands never block. A joint command becomes a straight line in joint space, a ``linear=True`` tool
command a dense chain of IK solutions along the Cartesian line
(:func:`rfgrasp_bt.ik.lines.line_joints`, 5 mm apart); :meth:`SimRobot.substep`
advances a set-point along that path within the joint velocity limits (scaled by
``joint_speed_scale``) and, for Cartesian paths, at ``linear_speed``; the joint motors (position
control, UR5e torque limits) track the set-point, so the arm is a dynamic body that can push and be
blocked, never teleported; while blocked (following error over :attr:`SimRobot.MAX_FOLLOWING_ERROR`)
the set-point waits instead of running ahead. A new command replaces the motion in progress and starts from the
current set-point. The set-point speeds up and slows down along its path in
:attr:`SimRobot.ACCELERATION_TIME` (a trapezoidal profile, as the UR controller's ``moveL``/``moveJ``
accelerations give): a step from rest to full speed within one physics step jolted items held by their
slanted faces out of the jaws at the start of a carry's lift (stress sorting seed 251). The fingers are
position-controlled with a force limit, so they stop on an object and keep squeezing it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from rfgrasp_bt.ik import solve_ik
from rfgrasp_bt.ik.lines import line_joints, pose_interpolation
from rfgrasp_bt.kinematics import UR5E, ArmModel, forward_kinematics, tool_pose
from rfgrasp_bt.kinematics import camera_pose as fk_camera_pose

from .urdf import ARM_JOINT_NAMES, FINGER_JOINT_NAMES, GRIPPER, GripperGeometry

__all__ = ["SimRobot"]


@dataclass
class _Waypoint:
    """A joint waypoint of the set-point's path, with the tool position a Cartesian path puts there (else None).

    ``tool`` (forward kinematics of ``joints``) and ``time_from_previous`` (the segment's time at full speed from
    the waypoint before) are fixed once the path is, so each is worked out once: the acceleration ramp looks several
    waypoints ahead every physics step, and working them out again each time cost most of a linear motion's
    simulation.
    """

    joints: np.ndarray
    tcp: np.ndarray | None
    tool: np.ndarray | None = field(default=None, repr=False)
    time_from_previous: float | None = field(default=None, repr=False)


class SimRobot:
    """The arm and gripper of a :class:`~rfgrasp_bt.sim.world.SimWorld` (built by the world)."""

    #: Joint distance (rad) under which a motion counts as settled.
    SETTLE_TOLERANCE = 0.004
    #: IK never returns a branch with the elbow or the first wrist joint lower than this (world z, m).
    MIN_ELBOW_HEIGHT = 0.10
    #: Following error (rad) beyond which the set-point waits for the arm: a blocked arm pushes with its
    #: torque limit but does not wind up a lead that would whip it forward once it comes free.
    #: Unobstructed tracking stays under 0.04 rad.
    MAX_FOLLOWING_ERROR = 0.08
    #: Seconds from rest to full speed along a path, and from full speed to rest at its end: the linear speed
    #: over the UR cell's default tool acceleration (0.15 m/s over 0.5 m/s^2); joint moves ramp alike.
    ACCELERATION_TIME = 0.3

    def __init__(
        self,
        client: int,
        body_id: int,
        base_pose: np.ndarray,
        start_joints: np.ndarray,
        physics_dt: float,
        arm: ArmModel = UR5E,
        gripper: GripperGeometry = GRIPPER,
        joint_speed_scale: float = 0.5,
        linear_speed: float = 0.15,
    ) -> None:
        self._client = client
        self.body_id = body_id
        self.base_pose = np.asarray(base_pose, dtype=float)
        self.arm = arm
        self.gripper = gripper
        self._dt = physics_dt
        self.joint_speed_scale = float(joint_speed_scale)
        self.linear_speed = float(linear_speed)
        names = {
            p.getJointInfo(body_id, i, physicsClientId=client)[1].decode(): i
            for i in range(p.getNumJoints(body_id, physicsClientId=client))
        }
        links = {
            p.getJointInfo(body_id, i, physicsClientId=client)[12].decode(): i
            for i in range(p.getNumJoints(body_id, physicsClientId=client))
        }
        self.link_index = links
        self._arm_joints = [names[n] for n in ARM_JOINT_NAMES]
        self._finger_joints = [names[n] for n in FINGER_JOINT_NAMES]
        self.finger_links = {links["left_finger"], links["right_finger"]}
        self.tcp_link = links["tcp"]
        self.camera_link = links["camera_optical"]
        q0 = np.asarray(start_joints, dtype=float)
        for j, q in zip(self._arm_joints, q0, strict=True):
            p.resetJointState(body_id, j, q, physicsClientId=client)
        for j in self._finger_joints:
            p.resetJointState(body_id, j, gripper.stroke / 2, physicsClientId=client)
        self._setpoint = q0.copy()
        self._setpoint_velocity = np.zeros(arm.dof)
        #: How fast the set-point moves along its path, as a fraction of the speed its limits allow (0: at rest).
        self._path_rate = 0.0
        #: Joint waypoints still to pass, each with its TCP position on Cartesian paths.
        self._path: list[_Waypoint] = []
        self._gripper_target = gripper.stroke
        #: Jaw openings of the last 12 physics steps: the fingers have stalled when they barely change.
        self._recent_openings: deque[float] = deque(maxlen=12)
        self.gripper_closures = 0
        self._apply_motors()

    # Robot protocol --------------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ARM_JOINT_NAMES

    def joint_positions(self) -> np.ndarray:
        states = p.getJointStates(self.body_id, self._arm_joints, physicsClientId=self._client)
        return np.array([s[0] for s in states])

    def joint_velocities(self) -> np.ndarray:
        states = p.getJointStates(self.body_id, self._arm_joints, physicsClientId=self._client)
        return np.array([s[1] for s in states])

    def tool_pose(self) -> np.ndarray:
        return tool_pose(self.joint_positions(), self.base_pose, self.arm)

    def flange_pose(self) -> np.ndarray:
        return forward_kinematics(self.joint_positions(), self.base_pose, self.arm)

    def camera_pose(self) -> np.ndarray:
        return fk_camera_pose(self.joint_positions(), self.base_pose, self.arm)

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray | None:
        seed = self.joint_positions() if seed is None else np.asarray(seed, dtype=float)
        return solve_ik(
            pose, seed, self.base_pose, self.arm.flange_to_tool, self.arm, min_elbow_height=self.MIN_ELBOW_HEIGHT
        )

    def reset_joints(self, q: np.ndarray) -> None:
        """Put the arm at ``q`` at rest, outside physics: for scene generation and tests, never for skills."""
        q = np.asarray(q, dtype=float)
        for j, value in zip(self._arm_joints, q, strict=True):
            p.resetJointState(self.body_id, j, value, physicsClientId=self._client)
        self._setpoint = q.copy()
        self._setpoint_velocity = np.zeros(self.arm.dof)
        self._path_rate = 0.0
        self._path = []
        self._apply_motors()

    def command_joints(self, q_target: np.ndarray) -> None:
        q = np.clip(np.asarray(q_target, dtype=float), self.arm.lower_limits, self.arm.upper_limits)
        self._path = [_Waypoint(q, None)]

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        pose = np.asarray(pose, dtype=float)
        start_q = self._setpoint  # a new command replaces the motion in progress, from where it is now
        if not linear:
            q = self.solve_ik(pose, start_q)
            if q is None:
                return False
            self.command_joints(q)
            return True
        start = tool_pose(start_q, self.base_pose, self.arm)
        joints = line_joints(self.solve_ik, start, pose, start_q)
        if joints is None:  # no IK somewhere on the line, or it switches branch: not a straight line
            return False
        n = len(joints)
        self._path = [
            _Waypoint(q, pose_interpolation(start, pose, k / n)[:3, 3].copy()) for k, q in enumerate(joints, 1)
        ]
        return True

    def motion_done(self) -> bool:
        if self._path:
            return False
        arm_settled = np.max(np.abs(self.joint_positions() - self._setpoint)) < self.SETTLE_TOLERANCE
        arm_still = np.max(np.abs(self.joint_velocities())) < 0.05
        return bool(arm_settled and arm_still and self.gripper_settled())

    def command_gripper(self, opening: float) -> None:
        opening = float(np.clip(opening, 0.0, self.gripper.stroke))
        if opening < self.gripper_opening() - 0.002:
            self.gripper_closures += 1
        self._gripper_target = opening
        self._recent_openings.clear()

    def gripper_opening(self) -> float:
        states = p.getJointStates(self.body_id, self._finger_joints, physicsClientId=self._client)
        return float(sum(s[0] for s in states))

    def gripper_settled(self) -> bool:
        """At the commanded opening, or stalled on something (an object between the fingers)."""
        if abs(self.gripper_opening() - self._gripper_target) < 0.002:
            return True
        recent = self._recent_openings
        return len(recent) == recent.maxlen and max(recent) - min(recent) < 0.001

    def stop(self) -> None:
        self._path = []
        self._setpoint = self.joint_positions()
        self._setpoint_velocity = np.zeros(self.arm.dof)
        self._path_rate = 0.0
        self._gripper_target = self.gripper_opening()

    # Simulation ------------------------------------------------------------------------------------

    @property
    def commanded_gripper_opening(self) -> float:
        return self._gripper_target

    def substep(self) -> None:
        """Advance the set-point by one physics step and send the motor commands."""
        previous = self._setpoint.copy()
        limits = self.arm.velocity_limits * self.joint_speed_scale
        here = _Waypoint(self._setpoint, None)
        if not self._path or np.max(np.abs(self.joint_positions() - self._setpoint)) > self.MAX_FOLLOWING_ERROR:
            self._path_rate = 0.0  # at rest, or blocked: the set-point waits for the arm
        else:
            self._path_rate = self._ramped_rate(here, limits)
        budget = self._path_rate * self._dt
        while self._path and budget > 1e-12:
            goal = self._path[0]
            needed = self._time_to(here, goal, limits)
            delta = goal.joints - self._setpoint
            if needed <= budget:
                self._setpoint = goal.joints.copy()
                self._path.pop(0)
                budget -= needed
                here = goal  # the set-point at the waypoint: its forward kinematics are the waypoint's
            else:
                self._setpoint = self._setpoint + delta * (budget / needed)
                budget = 0.0
        self._setpoint_velocity = (self._setpoint - previous) / self._dt
        self._apply_motors()
        self._recent_openings.append(self.gripper_opening())

    def _time_to(self, start: _Waypoint, goal: _Waypoint, limits: np.ndarray) -> float:
        """Seconds from ``start`` to the waypoint ``goal`` at full speed (the joint limits; the tool's on lines)."""
        needed = float(np.max(np.abs(goal.joints - start.joints) / limits))
        if goal.tcp is not None:
            if start.tool is None:
                start.tool = tool_pose(start.joints, self.base_pose, self.arm)[:3, 3]
            needed = max(needed, float(np.linalg.norm(goal.tcp - start.tool)) / self.linear_speed)
        return needed

    def _ramped_rate(self, here: _Waypoint, limits: np.ndarray) -> float:
        """The path rate of this physics step: up by ``dt / ACCELERATION_TIME`` from the last, at most 1, and low
        enough to come to rest at the path's end within the acceleration (one step's ramp at least, so it gets
        there). Only the waypoints within the stopping distance from ``here`` (the set-point) are looked at."""
        ramp = self.ACCELERATION_TIME
        stopping = self._path_rate**2 * ramp / 2 + self._dt
        remaining = self._time_to(here, self._path[0], limits)
        for k in range(1, len(self._path)):
            if remaining > stopping:
                break
            goal = self._path[k]
            if goal.time_from_previous is None:
                goal.time_from_previous = self._time_to(self._path[k - 1], goal, limits)
            remaining += goal.time_from_previous
        step = self._dt / ramp
        return max(step, min(1.0, self._path_rate + step, math.sqrt(2.0 * remaining / ramp)))

    def _apply_motors(self) -> None:
        p.setJointMotorControlArray(
            self.body_id,
            self._arm_joints,
            p.POSITION_CONTROL,
            targetPositions=self._setpoint.tolist(),
            targetVelocities=self._setpoint_velocity.tolist(),
            forces=[j.max_effort for j in self.arm.joints],
            positionGains=[0.6] * self.arm.dof,
            velocityGains=[1.0] * self.arm.dof,
            physicsClientId=self._client,
        )
        half = self._gripper_target / 2
        for j in self._finger_joints:
            p.setJointMotorControl2(
                self.body_id,
                j,
                p.POSITION_CONTROL,
                targetPosition=half,
                force=self.gripper.max_force,
                maxVelocity=self.gripper.max_speed,
                positionGain=0.5,
                physicsClientId=self._client,
            )
