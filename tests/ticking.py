"""Drive one skill against a world outside a tree: tick, step the world, until it finishes."""

from __future__ import annotations

from py_trees.common import Status

from rfgrasp_bt.interfaces import World
from rfgrasp_bt.skill import Skill


def tick_until_done(skill: Skill, world: World, max_ticks: int = 600) -> Status:
    for _ in range(max_ticks):
        skill.tick_once()
        if skill.status != Status.RUNNING:
            return skill.status
        world.step()
    raise AssertionError(f"{skill.name} still running after {max_ticks} ticks: {skill.feedback_message}")
