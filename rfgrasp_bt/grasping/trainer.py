"""One DQN learning step, as in Sec. V-B: Huber loss through the executed pixel only, SGD.

The label of a grasp is ``r + discount * max_a' Q(s', a')`` (0 future value after a terminal grasp,
i.e. when the target was lifted). Only the Q value of the executed (rotation, row, col) receives a
gradient, so only one rotation is passed forward during training.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from ..config import GraspingConfig
from .network import GraspQNetwork
from .replay import GraspObservation

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["DQNTrainer", "to_tensors"]


def to_tensors(observations: list[GraspObservation]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Batch observations into the network's ``color``, ``height`` and ``kernel`` tensors."""
    color = torch.from_numpy(np.stack([o.color for o in observations])).permute(0, 3, 1, 2).float() / 255.0
    height = torch.from_numpy(np.stack([o.height for o in observations]).astype(np.float32))[:, None]
    kernel = torch.from_numpy(np.stack([o.kernel for o in observations]).astype(np.float32))[:, None]
    return color, height, kernel


class DQNTrainer:
    """Owns the optimiser; computes labels and applies single-pixel Huber updates."""

    def __init__(
        self, network: GraspQNetwork, config: GraspingConfig = PAPER_GRASPING, learning_rate: float | None = None
    ) -> None:
        self.network = network
        self.config = config
        self.optimizer = torch.optim.SGD(
            network.parameters(),
            lr=config.learning_rate if learning_rate is None else learning_rate,
            momentum=config.momentum,
            weight_decay=config.weight_decay,
        )

    @torch.no_grad()
    def q_maps(self, observation: GraspObservation) -> np.ndarray:
        """All rotations' Q maps ``(R, c, c)`` (evaluation mode)."""
        was_training = self.network.training
        self.network.eval()
        q = self.network(*to_tensors([observation]))[0].numpy()
        self.network.train(was_training)
        return q

    def label(self, reward: float, next_observation: GraspObservation | None) -> float:
        """The TD target of one experience."""
        if next_observation is None:
            return float(reward)
        return float(reward + self.config.discount * self.q_maps(next_observation).max())

    def loss(self, observations: list[GraspObservation], actions: list[tuple[int, int, int]], labels: list[float]):
        """Huber loss of the executed pixels (a tensor with grad), and the predicted values."""
        color, height, kernel = to_tensors(observations)
        predictions = []
        for index, (rotation, row, col) in enumerate(actions):
            q = self.network(
                color[index : index + 1], height[index : index + 1], kernel[index : index + 1], torch.tensor([rotation])
            )
            predictions.append(q[0, 0, row, col])
        predicted = torch.stack(predictions)
        return F.smooth_l1_loss(predicted, torch.tensor(labels, dtype=predicted.dtype)), predicted.detach()

    def step(
        self, observations: list[GraspObservation], actions: list[tuple[int, int, int]], labels: list[float]
    ) -> tuple[float, np.ndarray]:
        """One SGD update; returns the loss before the update and the absolute TD errors (surprise)."""
        self.network.train()
        loss, predicted = self.loss(observations, actions, labels)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return float(loss.item()), np.abs(predicted.numpy() - np.asarray(labels))
