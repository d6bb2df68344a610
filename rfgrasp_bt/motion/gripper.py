"""The parallel-jaw gripper's openings that motions command and test.

Two "is something held" thresholds exist on purpose, and both live here so they are read side by side:
the grasp primitive judges a fresh grasp after its lift with :data:`HELD_AFTER_LIFT`; a carry watches
for an item slipping out with the lower :data:`STILL_HOLDING` (a held item settling in the jaws may
close them a little, which must not abort a carry). Changing either changes which grasps count.
"""

from __future__ import annotations

__all__ = ["GRIPPER_OPEN", "HELD_AFTER_LIFT", "STILL_HOLDING"]

#: Jaw opening (m) commanded to open the gripper fully.
GRIPPER_OPEN = 0.085
#: After a grasp's lift, a jaw opening above this (m) means something is held.
HELD_AFTER_LIFT = 0.004
#: While carrying, a jaw opening below this (m) means the fingers met: the item is gone.
STILL_HOLDING = 0.003
