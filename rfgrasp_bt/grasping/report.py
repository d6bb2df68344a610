"""What one grasp attempt hands the skills after it: the data ``attempt_grasp`` writes to its ``report`` port."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..interfaces import TagEstimate

if TYPE_CHECKING:  # torch is imported when a grasp is decided, not when the report type is declared
    from .policy import GraspDecision

__all__ = ["GraspReport"]


@dataclass
class GraspReport:
    """One grasp attempt, as the robot saw it: ``verify_rfid_moved`` tests the RF reads against the lift."""

    policy: str
    epc: str | None
    holding: bool
    reason: str
    decision: GraspDecision
    tool_lift_start: np.ndarray
    tool_lift_end: np.ndarray
    reads_before_lift: list[TagEstimate] = field(default_factory=list)
    #: The estimate the grasp aimed at: the tag's reads at rest before the grasp, fused. ``verify_rfid_moved``
    #: adds it to the reads taken while the jaws closed where the two agree (the grasp did not push the tag).
    estimate_before: TagEstimate | None = None
