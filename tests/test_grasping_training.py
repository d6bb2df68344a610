"""Rewards, prioritised replay and the DQN step."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rfgrasp_bt.config import GraspingConfig
from rfgrasp_bt.grasping.network import GraspQNetwork
from rfgrasp_bt.grasping.replay import Experience, GraspObservation, PrioritizedReplay, reward_threshold
from rfgrasp_bt.grasping.rewards import grasp_reward
from rfgrasp_bt.grasping.trainer import DQNTrainer
from rfgrasp_bt.perception.heightmap import rf_kernel

torch.set_num_threads(1)


def _observation(seed: int) -> GraspObservation:
    rng = np.random.default_rng(seed)
    height = np.zeros((55, 55), np.float32)
    r, c = rng.integers(10, 45, size=2)
    height[r - 6 : r + 6, c - 4 : c + 4] = 0.04
    color = np.full((55, 55, 3), 120, np.uint8)
    color[height > 0] = rng.integers(0, 255, size=3)
    return GraspObservation(color, height, rf_kernel((55, 55), np.array([27, 27]), 6.0))


def test_reward_is_one_for_the_target_capped_near_the_tag_and_zero_for_nothing() -> None:
    tag = np.array([0.1, 0.2, 0.03])
    assert grasp_reward(True, False, tag, tag + [0.05, 0, 0]) == 1.0
    assert grasp_reward(False, False, tag, tag) == 0.0
    assert grasp_reward(False, True, tag, tag + [0.005, 0, 0.05]) == 1.0  # within varrho = 7 mm, any height
    assert grasp_reward(False, True, tag, tag + [0.014, 0, 0]) == pytest.approx(0.5)
    far = grasp_reward(False, True, tag, tag + [0.07, 0, 0])
    assert far == pytest.approx(0.1) and far < grasp_reward(False, True, tag, tag + [0.02, 0, 0])


def test_replay_threshold_follows_the_paper() -> None:
    assert reward_threshold(0) == pytest.approx(0.05)
    assert reward_threshold(10) == pytest.approx(0.55)
    assert reward_threshold(1000) == pytest.approx(4.05)


def test_replay_alternates_pools_and_prefers_surprising_experiences() -> None:
    replay = PrioritizedReplay(capacity=50)
    obs = _observation(0)
    for i in range(20):
        replay.add(Experience(obs, (0, 1, 1), reward=1.0 if i % 5 == 0 else 0.0, next_observation=None, iteration=i))
    for i, experience in enumerate(replay.experiences):
        experience.surprise = 0.9 if i == 7 else 0.01
    above, below = replay.pools(iteration=500)  # threshold capped at the best reward stored
    assert above == [0, 5, 10, 15] and len(below) == 16
    rng = np.random.default_rng(0)
    draws = [replay.sample(500, rng) for _ in range(400)]
    rewarded = [d for d in draws if replay.experiences[d].reward == 1.0]
    assert len(rewarded) == 200  # one pool, then the other
    others = [d for d in draws if replay.experiences[d].reward == 0.0]
    assert others.count(7) > len(others) / 4  # rank 1 of 16 under a 1/k power law: about 30%


def test_replay_forgets_the_oldest_when_full() -> None:
    replay = PrioritizedReplay(capacity=3)
    for i in range(5):
        replay.add(Experience(_observation(i), (0, 0, 0), 0.0, None, iteration=i))
    assert [e.iteration for e in replay.experiences] == [2, 3, 4]


def test_label_adds_the_discounted_best_next_value() -> None:
    torch.manual_seed(0)
    trainer = DQNTrainer(GraspQNetwork())
    nxt = _observation(3)
    assert trainer.label(1.0, None) == 1.0
    assert trainer.label(0.0, nxt) == pytest.approx(0.2 * trainer.q_maps(nxt).max(), rel=1e-5)


def test_a_trainer_step_lowers_the_loss_on_a_fixed_batch() -> None:
    torch.manual_seed(0)
    network = GraspQNetwork()
    trainer = DQNTrainer(network, GraspingConfig())  # the paper's SGD settings
    observations = [_observation(i) for i in range(4)]
    actions = [(i * 3, 27, 27) for i in range(4)]
    labels = [1.0, 0.0, 1.0, 0.0]
    before, _ = trainer.loss(observations, actions, labels)
    losses = [trainer.step(observations, actions, labels)[0] for _ in range(15)]
    after, _ = trainer.loss(observations, actions, labels)
    assert after.item() < before.item()
    assert losses[-1] < losses[0]


def test_the_loss_is_the_huber_loss_of_the_executed_pixel_alone() -> None:
    torch.manual_seed(0)
    trainer = DQNTrainer(GraspQNetwork())
    obs = _observation(1)
    loss, predicted = trainer.loss([obs], [(5, 20, 30)], [1.0])
    q = trainer.q_maps(obs)[5, 20, 30]
    assert float(predicted[0]) == pytest.approx(q, abs=1e-5)
    expected = 0.5 * (1.0 - q) ** 2 if abs(1.0 - q) < 1 else abs(1.0 - q) - 0.5
    assert loss.item() == pytest.approx(expected, abs=1e-5)
