"""The spatio-temporal grasp reward of Sec. V-B.

r = 1 when the target is lifted; ``min(varrho / ||p - g||, 1)`` when another item is lifted, with
``p`` the tag's (RF) position and ``g`` the grasp point; 0 when nothing is lifted. The paper prints
``max(varrho / ||p - g||, 1)``, which would make every grasp of another item worth at least as much
as grasping the target; its text says the maximum reward goes to grasps within the RF resolution
(varrho = 7 mm), which is the capped form used here: 1 within varrho of the tag, falling off as
1/distance beyond it. The distance is measured in the table plane: the policy chooses where to grasp
in x and y (the height follows from the map), and an item lying right on top of the tag is exactly
the item the paper wants removed first, so its height above the tag should not cut its reward.
"""

from __future__ import annotations

import numpy as np

from ..config import GraspingConfig

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["grasp_reward"]


def grasp_reward(
    lifted_target: bool,
    lifted_other: bool,
    tag_position: np.ndarray,
    grasp_position: np.ndarray,
    config: GraspingConfig = PAPER_GRASPING,
) -> float:
    """The reward of one grasp attempt (positions in metres; only x and y are compared)."""
    if lifted_target:
        return 1.0
    if not lifted_other:
        return 0.0
    offset = np.asarray(tag_position, float)[:2] - np.asarray(grasp_position, float)[:2]
    distance = float(np.linalg.norm(offset))
    return 1.0 if distance <= config.varrho else config.varrho / distance
