"""Prioritised experience replay as the paper describes it (Sec. V-B, Training Details).

The paper replays experiences "with rewards >= rho_i", rho_i = 0.05 + min(0.05 * iteration, 4),
with stochastic rank-based prioritisation drawn from a power law. Rewards never exceed 1, so read
literally the pool would be empty from iteration 20 on. Here the threshold is capped at the best
reward stored, so the pool grows from "any reward" toward "the best grasps", and replay alternates
that pool with its complement (VPG alternates reward classes the same way), so failures are
replayed too. Inside a pool, experiences are ranked by surprise (the last absolute TD error) and
rank ``k`` (1 = most surprising) is drawn with probability proportional to ``k ** -alpha``
(Schaul et al. 2016, rank-based variant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GraspObservation", "Experience", "PrioritizedReplay", "reward_threshold"]


@dataclass
class GraspObservation:
    """The network's input for one decision: attention crops, compactly stored (colour uint8, heights m)."""

    color: np.ndarray  # (c, c, 3) uint8
    height: np.ndarray  # (c, c) float32, metres above the table
    kernel: np.ndarray  # (c, c) float32 in [0, 1]


@dataclass
class Experience:
    observation: GraspObservation
    action: tuple[int, int, int]  # (rotation, row, col) in the crop
    reward: float
    next_observation: GraspObservation | None  # None: terminal (the target was grasped, or the scene ended)
    iteration: int
    surprise: float = 1.0


def reward_threshold(iteration: int) -> float:
    """The paper's replay threshold rho_i."""
    return 0.05 + min(0.05 * iteration, 4.0)


class PrioritizedReplay:
    """A bounded store of grasp experiences with the paper's threshold and rank-based sampling."""

    def __init__(self, capacity: int = 2000, alpha: float = 1.0) -> None:
        self.capacity = capacity
        self.alpha = alpha
        self.experiences: list[Experience] = []
        self._draws = 0

    def __len__(self) -> int:
        return len(self.experiences)

    def add(self, experience: Experience) -> int:
        """Store an experience (the oldest goes when full); returns its index."""
        if len(self.experiences) >= self.capacity:
            self.experiences.pop(0)
        self.experiences.append(experience)
        return len(self.experiences) - 1

    def pools(self, iteration: int) -> tuple[list[int], list[int]]:
        """Indices of the rewarded pool (reward >= capped threshold) and of the rest."""
        if not self.experiences:
            return [], []
        rewards = np.array([e.reward for e in self.experiences])
        best = float(rewards.max())
        threshold = min(reward_threshold(iteration), best) if best > 0 else reward_threshold(iteration)
        above = np.flatnonzero(rewards >= threshold - 1e-9).tolist()
        below = np.flatnonzero(rewards < threshold - 1e-9).tolist()
        return above, below

    def sample(self, iteration: int, rng: np.random.Generator) -> int | None:
        """One experience index, or None when the store is empty."""
        above, below = self.pools(iteration)
        pools = [pool for pool in (above, below) if pool]
        if not pools:
            return None
        pool = pools[self._draws % len(pools)]
        self._draws += 1
        surprise = np.array([self.experiences[i].surprise for i in pool])
        ranked = np.asarray(pool)[np.argsort(-surprise, kind="stable")]
        weights = np.arange(1, len(ranked) + 1, dtype=float) ** -self.alpha
        return int(rng.choice(ranked, p=weights / weights.sum()))

    def update_surprise(self, index: int, surprise: float) -> None:
        self.experiences[index].surprise = float(surprise)
