"""Grasp success of a policy on held-out seeded scenes (seeds from ``HELD_OUT_SEED`` up, never trained on).

Greedy decisions (no exploration). Each attempt counts as a success when it lifts the target or an
item lying on it (the item RF-Grasp wants out of the way first); the figures for "anything lifted"
and "target lifted" are reported beside it. Scenes where the policy has nothing to attend to (the
colour baseline with no green in view) are skipped and counted, not scored as attempts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ..config import GraspingConfig
from .environment import GraspEnvironment
from .policy import GraspPolicy
from .scenes import HELD_OUT_SEED

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["GraspEvaluation", "evaluate_policy"]


@dataclass(frozen=True)
class GraspEvaluation:
    policy: str
    attempts: int
    successes: int
    lifted: int
    target_lifted: int
    scenes: int
    skipped_scenes: int
    first_seed: int
    collisions: int = 0
    scene_family: str = "piles"
    observation: str = "overhead"

    @property
    def success_rate(self) -> float:
        return self.successes / self.attempts if self.attempts else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "success_rate": round(self.success_rate, 4)}


def evaluate_policy(
    policy: GraspPolicy,
    attempts: int = 30,
    first_seed: int = HELD_OUT_SEED,
    max_attempts_per_scene: int = 5,
    config: GraspingConfig = PAPER_GRASPING,
    scenes: str = "piles",
    observation: str = "overhead",
) -> GraspEvaluation:
    """Greedy grasps on the held-out scenes of a family (``scenes``), seen as ``observation`` height maps."""
    attention = "color" if policy.kind == "color" else "rf"
    env = GraspEnvironment(attention, config, max_attempts_per_scene, scenes=scenes, observation=observation)
    done = successes = lifted = target_lifted = collisions = scenes_run = skipped = 0
    seed = first_seed
    try:
        while done < attempts:
            env.reset(seed)
            seed += 1
            scenes_run += 1
            crop = env.observe()
            if crop is None:
                skipped += 1
                continue
            while done < attempts and crop is not None:
                result = env.execute(policy.decide(crop, feasible=env.feasible()))
                done += 1
                successes += int(result.success)
                lifted += int(result.lifted is not None)
                target_lifted += int(result.target_lifted)
                collisions += result.collisions
                crop = None if env.done else env.observe()
    finally:
        env.close()
    return GraspEvaluation(
        policy.kind,
        done,
        successes,
        lifted,
        target_lifted,
        scenes_run,
        skipped,
        first_seed,
        collisions,
        scenes,
        observation,
    )
