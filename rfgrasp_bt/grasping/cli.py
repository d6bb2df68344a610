"""``rfgrasp train-grasp`` and ``rfgrasp eval-grasp``: train the grasp Q network in the pybullet world, export
the model, and measure a model on held-out scenes."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..config import GraspingConfig
from .scenes import SCENE_FAMILIES

__all__ = ["train_grasp", "eval_grasp", "export_model"]


def export_model(run: Any, model_path: Path, command: str) -> None:
    """Write the shipped artefacts next to each other: weights (.pt), training log (.csv), how it was made (.json)."""
    from .checkpoint import save_checkpoint

    model_path.parent.mkdir(parents=True, exist_ok=True)
    rows = run.log_path.read_text().splitlines() if run.log_path.exists() else []
    metadata = {
        "command": command,
        "iterations": run.iteration,
        "scenes": run.scene,
        "options": run.options.__dict__,
    }
    save_checkpoint(model_path, run.network, run.options.attention, run.iteration, None, metadata)
    log_copy = model_path.with_name(f"{model_path.stem}_training.csv")
    fd, tmp = tempfile.mkstemp(dir=model_path.parent, suffix=".tmp")
    os.close(fd)
    shutil.copyfile(run.log_path, tmp) if rows else Path(tmp).write_text("")
    os.chmod(tmp, 0o644)
    os.replace(tmp, log_copy)
    from .checkpoint import load_checkpoint

    info = {
        "model": model_path.name,
        "training_log": log_copy.name,
        "command": command,
        "attention": run.options.attention,
        "trunk": run.options.trunk,
        "iterations": run.iteration,
        "scenes": run.scene,
        "sha256": load_checkpoint(model_path)["sha256"],
        "paper_parameters": GraspingConfig().__dict__,
        "learning_rate": run.options.learning_rate or GraspingConfig().learning_rate,
        "scene_family": run.options.scenes,
        "observation": run.options.observation,
        **({"fine_tuned_from": run.options.extra["fine_tuned_from"]} if "fine_tuned_from" in run.options.extra else {}),
    }
    fd, tmp = tempfile.mkstemp(dir=model_path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as handle:
        json.dump(info, handle, indent=2, sort_keys=True)
        handle.write("\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, model_path.with_suffix(".json"))


def _scenes_option(default: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--scenes``: a family of :data:`rfgrasp_bt.grasping.scenes.SCENE_FAMILIES`."""
    return click.option(
        "--scenes",
        type=click.Choice(list(SCENE_FAMILIES)),
        default=default,
        show_default=True,
        help="piles: a target in a heap; search: the search suites' layouts (boxes, dividers, piles)",
    )


def _observation_option(default: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--observation``: where the height maps come from (:data:`rfgrasp_bt.grasping.environment.OBSERVATIONS`)."""
    return click.option(
        "--observation",
        type=click.Choice(["overhead", "wrist"]),
        default=default,
        show_default=True,
        help="height maps from a fixed overhead camera, or fused from wrist-camera views as at run time",
    )


@click.command("train-grasp")
@click.option(
    "--attention",
    type=click.Choice(["rf", "color"]),
    default="rf",
    show_default=True,
    help="rf: RF kernel attention; color: the green-mask baseline",
)
@click.option("--iterations", type=click.IntRange(1), default=500, show_default=True, help="grasp attempts to train on")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/train_grasp"),
    show_default=True,
    help="run folder: checkpoint.pt, replay.npz, log.csv, run.json",
)
@click.option("--resume", is_flag=True, help="continue the run in --out from its last checkpoint")
@click.option(
    "--model",
    "model_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="also export the model (+ _training.csv, .json) here at every checkpoint: rfgrasp_bt/models/grasp_rf.pt",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--trunk", type=click.Choice(["compact", "densenet121"]), default="compact", show_default=True)
@click.option("--checkpoint-every", type=click.IntRange(1), default=25, show_default=True)
@click.option("--max-attempts", type=click.IntRange(1), default=5, show_default=True, help="grasps per scene")
@click.option("--learning-rate", type=float, default=None, help="SGD learning rate (default: the paper's 1e-4)")
@click.option("--epsilon-start", type=float, default=0.5, show_default=True)
@click.option("--epsilon-end", type=float, default=0.1, show_default=True)
@click.option("--epsilon-decay", type=float, default=0.995, show_default=True)
@click.option("--threads", type=click.IntRange(1), default=1, show_default=True, help="torch CPU threads")
@click.option("--rerun", "rerun_path", default=None, help="record loss and success to this .rrd (or 'spawn')")
@_scenes_option("piles")
@_observation_option("overhead")
@click.option(
    "--init-model",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="fine-tune: start from this model's weights",
)
def train_grasp(
    attention: str,
    iterations: int,
    out_dir: Path,
    resume: bool,
    model_path: Path | None,
    seed: int,
    trunk: str,
    checkpoint_every: int,
    max_attempts: int,
    learning_rate: float | None,
    epsilon_start: float,
    epsilon_end: float,
    epsilon_decay: float,
    threads: int,
    rerun_path: str | None,
    scenes: str,
    observation: str,
    init_model: Path | None,
) -> None:
    """Train the RF-Grasp DQN (or the colour baseline) in simulation, with a progress bar and a CSV log."""
    import rerun as rr
    import torch
    from tqdm import tqdm

    from ..viz.logger import RerunLogger
    from .training import TrainingOptions, TrainingRun

    torch.set_num_threads(threads)
    options = TrainingOptions(
        attention=attention,
        iterations=iterations,
        seed=seed,
        trunk=trunk,
        epsilon_start=epsilon_start,
        epsilon_end=epsilon_end,
        epsilon_decay=epsilon_decay,
        checkpoint_every=checkpoint_every,
        max_attempts=max_attempts,
        learning_rate=learning_rate,
        scenes=scenes,
        observation=observation,
        init_model=str(init_model) if init_model is not None else None,
    )
    command = "rfgrasp train-grasp " + shlex.join(sys.argv[2:] if Path(sys.argv[0]).name == "rfgrasp" else sys.argv[1:])
    logger = RerunLogger.from_option(rerun_path)
    progress = tqdm(total=iterations, desc=f"train-grasp {attention}", unit="grasp")

    def on_iteration(row: dict[str, Any]) -> None:
        progress.update(1)
        progress.set_postfix(loss=f"{row['loss']:.4f}", success50=f"{row['success_rate_50']:.2f}", eps=row["epsilon"])
        if logger.enabled:
            logger.recording.set_time("iteration", sequence=int(row["iteration"]))  # type: ignore[union-attr]
            logger.log("train/loss", rr.Scalars(float(row["loss"])))
            logger.log("train/success_rate_50", rr.Scalars(float(row["success_rate_50"])))
            logger.log("train/reward", rr.Scalars(float(row["reward"])))
        if model_path is not None and (int(row["iteration"]) + 1) % checkpoint_every == 0:
            export_model(run, model_path, command)

    run = TrainingRun(out_dir, options, resume=resume, on_iteration=on_iteration)
    progress.update(run.iteration)
    summary = run.run()
    progress.close()
    if model_path is not None:
        export_model(run, model_path, command)
    logger.close()
    click.echo(json.dumps(summary))


@click.command("eval-grasp")
@click.option(
    "--policy",
    "kind",
    type=click.Choice(["rf", "color", "heuristic"]),
    default="rf",
    show_default=True,
    help="rf: RF-attention DQN; color: the green-mask baseline; heuristic: the named ablation",
)
@click.option(
    "--model",
    "model_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="checkpoint to evaluate (default: the shipped model of the policy)",
)
@click.option("--attempts", type=click.IntRange(1), default=30, show_default=True)
@_scenes_option("search")
@_observation_option("wrist")
@click.option("--max-attempts", type=click.IntRange(1), default=5, show_default=True, help="grasps per scene")
@click.option("--json", "as_json", is_flag=True, help="print the figures as one JSON object")
def eval_grasp(
    kind: str,
    model_path: Path | None,
    attempts: int,
    scenes: str,
    observation: str,
    max_attempts: int,
    as_json: bool,
) -> None:
    """Grasp success of a grasp policy on held-out simulated scenes (seeds never trained on), greedy.

    A success lifts the target or an item lying on it; collisions count contacts of the arm with
    anything but what it grasps.
    """
    import torch

    from .evaluation import evaluate_policy
    from .policy import load_policy

    torch.set_num_threads(1)
    policy = load_policy(kind, model_path)
    result = evaluate_policy(
        policy, attempts, max_attempts_per_scene=max_attempts, scenes=scenes, observation=observation
    )
    if as_json:
        click.echo(json.dumps({**result.as_dict(), "model": str(model_path) if model_path else "shipped"}))
        return
    click.echo(
        f"{kind} on held-out {scenes} scenes ({observation} height maps): {result.success_rate:.1%} "
        f"({result.successes}/{result.attempts}); anything lifted {result.lifted}, target lifted "
        f"{result.target_lifted}; {result.collisions} collisions; {result.scenes} scenes, "
        f"{result.skipped_scenes} without attention"
    )
