"""The training run behind ``rfgrasp train-grasp``: act, store, learn, log, checkpoint, resume.

Per iteration: observe the scene, choose a grasp epsilon-greedily, execute it, store the experience
(the next observation is its successor state; a lifted target ends the episode), take one SGD step
on it and one on a prioritised replay sample (labels recomputed with the current network), log a
CSV row. Every ``checkpoint_every`` iterations (and at the end) the network, optimiser state and
replay store are written atomically to the run folder, so ``resume`` continues where a run stopped.
Randomness is derived from ``(seed, iteration)`` and scenes from ``(seed, scene index)``, so a
resumed run makes the same choices a straight run would have made from that point.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..config import GraspingConfig
from .checkpoint import load_checkpoint, save_checkpoint
from .environment import GraspEnvironment
from .network import GraspQNetwork, NetworkConfig
from .policy import GraspPolicy
from .replay import Experience, GraspObservation, PrioritizedReplay
from .scenes import HELD_OUT_SEED
from .trainer import DQNTrainer

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["TrainingOptions", "TrainingRun", "CSV_FIELDS"]

CSV_FIELDS = (
    "iteration",
    "scene",
    "attempt",
    "explored",
    "epsilon",
    "q_value",
    "reward",
    "label",
    "lifted",
    "target_lifted",
    "success",
    "loss",
    "replay_loss",
    "success_rate_50",
    "wall_s",
    "collisions",
)


@dataclass
class TrainingOptions:
    attention: str = "rf"
    iterations: int = 500
    seed: int = 0
    trunk: str = "compact"
    epsilon_start: float = 0.5
    epsilon_end: float = 0.1
    epsilon_decay: float = 0.995
    checkpoint_every: int = 25
    max_attempts: int = 5
    learning_rate: float | None = None  # None: the paper's, from GraspingConfig
    replay_capacity: int = 2000
    scenes: str = "piles"  # a family of grasping.scenes.SCENE_FAMILIES
    observation: str = "overhead"  # grasping.environment.OBSERVATIONS
    init_model: str | None = None  # start from this model's weights (fine-tuning) instead of random ones
    extra: dict[str, Any] = field(default_factory=dict)

    def epsilon(self, iteration: int) -> float:
        return max(self.epsilon_start * self.epsilon_decay**iteration, self.epsilon_end)


def _write_json(path: Path, data: dict[str, Any]) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as handle:
        json.dump(data, handle, indent=2, sort_keys=True)
        handle.write("\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _save_replay(path: Path, replay: PrioritizedReplay) -> None:
    """The replay store as one compressed ``.npz`` (arrays only, loaded with ``allow_pickle=False``)."""
    items = replay.experiences
    has_next = np.array([e.next_observation is not None for e in items], dtype=bool)
    blank = np.zeros_like(items[0].observation.height) if items else np.zeros((0, 0), np.float32)

    def stack(attribute: str, successor: bool) -> np.ndarray:
        out = []
        for e in items:
            obs = e.next_observation if successor else e.observation
            if obs is None:
                obs = GraspObservation(np.zeros_like(e.observation.color), blank, blank)
            out.append(getattr(obs, attribute))
        return np.stack(out) if out else np.zeros((0,))

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp.npz")
    os.close(fd)
    np.savez_compressed(
        tmp,
        color=stack("color", False),
        height=stack("height", False).astype(np.float16),
        kernel=stack("kernel", False).astype(np.float16),
        next_color=stack("color", True),
        next_height=stack("height", True).astype(np.float16),
        next_kernel=stack("kernel", True).astype(np.float16),
        has_next=has_next,
        action=np.array([e.action for e in items], dtype=np.int64).reshape(-1, 3),
        reward=np.array([e.reward for e in items], dtype=np.float64),
        iteration=np.array([e.iteration for e in items], dtype=np.int64),
        surprise=np.array([e.surprise for e in items], dtype=np.float64),
    )
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _load_replay(path: Path, replay: PrioritizedReplay) -> None:
    with np.load(path, allow_pickle=False) as data:
        for i in range(len(data["reward"])):
            obs = GraspObservation(
                data["color"][i], data["height"][i].astype(np.float32), data["kernel"][i].astype(np.float32)
            )
            nxt = None
            if data["has_next"][i]:
                nxt = GraspObservation(
                    data["next_color"][i],
                    data["next_height"][i].astype(np.float32),
                    data["next_kernel"][i].astype(np.float32),
                )
            replay.add(
                Experience(
                    obs,
                    tuple(int(a) for a in data["action"][i]),
                    float(data["reward"][i]),
                    nxt,
                    int(data["iteration"][i]),
                    float(data["surprise"][i]),
                )
            )


class TrainingRun:
    """A resumable training run in ``out_dir`` (checkpoint.pt, replay.npz, log.csv, run.json)."""

    def __init__(
        self,
        out_dir: str | Path,
        options: TrainingOptions,
        config: GraspingConfig = PAPER_GRASPING,
        resume: bool = False,
        on_iteration: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.options = options
        self.config = config
        self.on_iteration = on_iteration
        self.checkpoint_path = self.out_dir / "checkpoint.pt"
        self.replay_path = self.out_dir / "replay.npz"
        self.log_path = self.out_dir / "log.csv"
        self.network = GraspQNetwork(
            NetworkConfig(trunk=options.trunk, rotations=config.rotations, discount=config.discount)
        )
        self.trainer = DQNTrainer(self.network, config, options.learning_rate)
        self.replay = PrioritizedReplay(options.replay_capacity)
        self.iteration = 0
        self.scene = 0
        self.wall_before = 0.0
        self.recent: deque[float] = deque(maxlen=50)
        if resume and self.checkpoint_path.exists():
            self._resume()
        else:
            if options.init_model:
                self._start_from(options.init_model)
            if self.log_path.exists():
                self.log_path.unlink()

    def _start_from(self, model: str) -> None:
        """Fine-tune: the weights of ``model`` (a checkpoint of the same trunk and attention)."""
        payload = load_checkpoint(model)
        if payload.get("attention") != self.options.attention:
            raise ValueError(f"{model}: a {payload.get('attention')} model, not {self.options.attention}")
        self.network.load_state_dict(payload["state_dict"])
        info = Path(model).with_suffix(".json")
        made_by = json.loads(info.read_text()).get("command") if info.is_file() else None
        self.options.extra["fine_tuned_from"] = {"model": str(model), "sha256": payload["sha256"], "command": made_by}

    def _resume(self) -> None:
        payload = load_checkpoint(self.checkpoint_path)
        self.network.load_state_dict(payload["state_dict"])
        if "optimizer" in payload:
            self.trainer.optimizer.load_state_dict(payload["optimizer"])
        meta = payload["metadata"]
        self.iteration = int(payload["iteration"])
        self.scene = int(meta.get("scene", 0)) + 1  # the interrupted scene is replaced by a fresh one
        self.wall_before = float(meta.get("wall_s", 0.0))
        if self.replay_path.exists():
            _load_replay(self.replay_path, self.replay)
        if self.log_path.exists():  # keep the rows the checkpoint covers, drop any written after it
            with self.log_path.open() as handle:
                rows = [r for r in csv.DictReader(handle) if int(r["iteration"]) < self.iteration]
            self._write_rows(rows, mode="w")
            self.recent.extend(float(r["success"]) for r in rows[-50:])

    def _write_rows(self, rows: list[dict[str, Any]], mode: str = "a") -> None:
        new = mode == "w" or not self.log_path.exists()
        with self.log_path.open(mode, newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
            if new:
                writer.writeheader()
            writer.writerows(rows)

    def checkpoint(self, wall_s: float) -> None:
        metadata = {"scene": self.scene, "wall_s": wall_s, "options": asdict(self.options), "seed": self.options.seed}
        if len(self.replay):
            _save_replay(self.replay_path, self.replay)
        save_checkpoint(
            self.checkpoint_path, self.network, self.options.attention, self.iteration, self.trainer.optimizer, metadata
        )

    def _replay_step(self, rng: np.random.Generator) -> float:
        index = self.replay.sample(self.iteration, rng)
        if index is None:
            return float("nan")
        e = self.replay.experiences[index]
        label = self.trainer.label(e.reward, e.next_observation)
        loss, surprise = self.trainer.step([e.observation], [e.action], [label])
        self.replay.update_surprise(index, float(surprise[0]))
        return loss

    def run(self) -> dict[str, Any]:
        """Train until ``options.iterations``; returns a summary (also written to run.json)."""
        torch.manual_seed(self.options.seed + self.iteration)
        env = GraspEnvironment(
            self.options.attention,
            self.config,
            self.options.max_attempts,
            scenes=self.options.scenes,
            observation=self.options.observation,
        )
        policy = GraspPolicy(self.options.attention, self.network, self.config)
        start = time.monotonic()
        observation = None
        try:
            while self.iteration < self.options.iterations:
                if env.done or observation is None:
                    env.reset(self._scene_seed())
                    observation = env.observe()
                    if observation is None:  # nothing to attend to (colour: no green in view)
                        self.scene += 1
                        env.done = True
                        continue
                rng = np.random.default_rng([self.options.seed, self.iteration])
                epsilon = self.options.epsilon(self.iteration)
                decision = policy.decide(observation, epsilon, rng, feasible=env.feasible())
                result = env.execute(decision)
                next_observation = None if env.done else env.observe()
                if not env.done and next_observation is None:
                    env.done = True
                terminal = result.target_lifted
                experience = Experience(
                    observation.observation,
                    (decision.rotation, decision.row, decision.col),
                    result.reward,
                    None if terminal or next_observation is None else next_observation.observation,
                    self.iteration,
                )
                label = self.trainer.label(experience.reward, experience.next_observation)
                loss, surprise = self.trainer.step([experience.observation], [experience.action], [label])
                experience.surprise = float(surprise[0])
                self.replay.add(experience)
                replay_loss = self._replay_step(rng)
                self.recent.append(float(result.success))
                wall = self.wall_before + time.monotonic() - start
                row = {
                    "iteration": self.iteration,
                    "scene": self.scene,
                    "attempt": env.attempts,
                    "explored": int(decision.explored),
                    "epsilon": round(epsilon, 4),
                    "q_value": round(decision.q_value, 4),
                    "reward": round(result.reward, 4),
                    "label": round(label, 4),
                    "lifted": result.lifted or "",
                    "target_lifted": int(result.target_lifted),
                    "success": int(result.success),
                    "loss": round(loss, 6),
                    "replay_loss": round(replay_loss, 6),
                    "success_rate_50": round(float(np.mean(self.recent)), 4),
                    "wall_s": round(wall, 1),
                    "collisions": result.collisions,
                }
                self._write_rows([row])
                self.iteration += 1
                if self.on_iteration is not None:
                    self.on_iteration(row)
                observation = next_observation
                if env.done:
                    self.scene += 1
                if self.iteration % self.options.checkpoint_every == 0:
                    self.checkpoint(wall)
            wall = self.wall_before + time.monotonic() - start
            self.checkpoint(wall)
        finally:
            env.close()
        summary = {
            "iterations": self.iteration,
            "scenes": self.scene,
            "wall_s": round(wall, 1),
            "success_rate_last_50": round(float(np.mean(self.recent)), 4) if self.recent else None,
        }
        _write_json(self.out_dir / "run.json", {"options": asdict(self.options), **summary})
        return summary

    def _scene_seed(self) -> int:
        """Training scene seeds: below HELD_OUT_SEED, distinct per (seed, scene)."""
        return (self.options.seed * 100_003 + self.scene) % HELD_OUT_SEED
