"""The motion layer every skill moves the robot through: steps, sequencing and the grasp primitive.

- :mod:`.poses`: top-down tool poses, yaw and joint-step arithmetic.
- :mod:`.gripper`: the jaw openings commanded and the "is something held" thresholds.
- :mod:`.moves`: "straight line, else joint move" (:func:`move_straight_or_joint`), the one fallback.
- :mod:`.script`: :class:`MotionScript`, non-blocking sequences of tool moves, gripper moves and pauses.
- :mod:`.carry`: carrying a held item (lift, level carry round the base axis, release).
- :mod:`.spots`: where an item goes down (spread along a place, a free spot near the work).
- :mod:`.links`: the arm's links against the fused map (:func:`way_clear`: a route of straight legs;
  :func:`joint_move_clear`: a joint move).
- :mod:`.grasp`: :class:`GraspPrimitive`, the ticked top-down grasp (open, rise, approach, turn, descend, close, lift).
- :mod:`.wrist`: the other wrist configuration of a top-down grasp, for a wrist that would hang over a box's edge.

Everything goes through :class:`rfgrasp_bt.interfaces.Robot`, never the simulator, and nothing here
blocks: a skill advances a script or a primitive once per tick.
"""

from .carry import (
    CARRY_HEIGHT,
    MIN_CARRY_RADIUS,
    carry_steps,
    carry_waypoints,
    lift_steps,
    look_down_steps,
    lowering_steps,
    release_height_clear_of,
    release_steps,
)
from .grasp import GRASP_FAILURES, GraspOutcome, GraspPrimitive, clearer_half_turn
from .gripper import GRIPPER_OPEN, HELD_AFTER_LIFT, STILL_HOLDING
from .links import ALL_SPHERES, ARM_CLEARANCE, joint_move_clear, way_clear
from .moves import move_straight_or_joint
from .poses import joint_step, tool_yaw, top_down_pose, yaw_near
from .script import GripperMove, MotionScript, Pause, Step, ToolMove, settle_ticks
from .spots import choose_set_aside_spot, free_spot_near, set_aside_spot, spread_spot

__all__ = [
    "ALL_SPHERES",
    "ARM_CLEARANCE",
    "GRASP_FAILURES",
    "CARRY_HEIGHT",
    "GRIPPER_OPEN",
    "HELD_AFTER_LIFT",
    "MIN_CARRY_RADIUS",
    "STILL_HOLDING",
    "GraspOutcome",
    "GraspPrimitive",
    "GripperMove",
    "MotionScript",
    "Pause",
    "Step",
    "ToolMove",
    "carry_waypoints",
    "choose_set_aside_spot",
    "clearer_half_turn",
    "free_spot_near",
    "joint_step",
    "lift_steps",
    "look_down_steps",
    "move_straight_or_joint",
    "release_steps",
    "release_height_clear_of",
    "carry_steps",
    "lowering_steps",
    "set_aside_spot",
    "settle_ticks",
    "spread_spot",
    "tool_yaw",
    "top_down_pose",
    "way_clear",
    "joint_move_clear",
    "yaw_near",
]
