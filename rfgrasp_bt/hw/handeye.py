"""Hand-eye calibration of the wrist camera (eye-in-hand): the flange-to-camera transform ``X``.

With the flange at poses ``G_i`` (robot base frame) and a fixed calibration target seen at ``C_i``
(target in the camera frame, e.g. a checkerboard through ``cv2.solvePnP``), ``G_i X C_i`` is the same
for every ``i``. Each pair of samples gives ``A X = X B`` with ``A = G_i^-1 G_j`` and
``B = C_i C_j^-1``, solved in closed form by Park and Martin ("Robot sensor calibration: solving
AX = XB on the Euclidean group", IEEE Trans. Robotics and Automation 10(5), 1994): the rotation from
the log maps, ``R_X = (M^T M)^(-1/2) M^T`` with ``M = sum_k beta_k alpha_k^T``, then the translation
by least squares over ``(R_A - I) t_X = R_X t_B - t_A``. At least three samples with rotations about
non-parallel axes are needed; more, spread over the workspace, average the detection noise.

``rfgrasp hand-eye SAMPLES.yaml`` reads the samples (UR pose vectors) and prints the cell file's
``camera.hand_eye`` block.
"""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np
from scipy.spatial.transform import Rotation

from rfgrasp_bt.errors import InputError, Problem
from rfgrasp_bt.yamlpos import load, location_of

from .ur import ur_to_pose

__all__ = ["calibrate_hand_eye", "hand_eye_command"]


def calibrate_hand_eye(flange_poses: list[np.ndarray], target_poses: list[np.ndarray]) -> np.ndarray:
    """``X`` (4x4, flange to camera) from flange poses in the base frame and target poses in the camera frame."""
    if len(flange_poses) != len(target_poses) or len(flange_poses) < 3:
        raise ValueError("hand-eye calibration needs at least 3 samples, each a flange pose and a target pose")
    pairs = []
    for i in range(len(flange_poses)):
        for j in range(i + 1, len(flange_poses)):
            A = np.linalg.inv(flange_poses[i]) @ flange_poses[j]
            B = target_poses[i] @ np.linalg.inv(target_poses[j])
            pairs.append((A, B))
    M = np.zeros((3, 3))
    for A, B in pairs:
        alpha = Rotation.from_matrix(A[:3, :3]).as_rotvec()
        beta = Rotation.from_matrix(B[:3, :3]).as_rotvec()
        M += np.outer(beta, alpha)
    eigenvalues, eigenvectors = np.linalg.eigh(M.T @ M)
    if eigenvalues.min() < 1e-10:
        raise ValueError("the samples' rotations are (nearly) about one axis: rotate the wrist about others too")
    R = eigenvectors @ np.diag(eigenvalues**-0.5) @ eigenvectors.T @ M.T
    lhs = np.vstack([A[:3, :3] - np.eye(3) for A, _ in pairs])
    rhs = np.concatenate([R @ B[:3, 3] - A[:3, 3] for A, B in pairs])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    return X


def _samples(path: Path) -> tuple[list[np.ndarray], list[np.ndarray]]:
    doc = load(path)
    samples = doc.get("samples") if isinstance(doc, dict) else None
    if not isinstance(samples, list):
        raise InputError(Problem(str(path), 1, 1, "expected 'samples:', a list of {flange: [6], target: [6]}"))
    flanges, targets, problems = [], [], []
    for i, sample in enumerate(samples):
        line, col = location_of(samples, i)
        ok = isinstance(sample, dict) and all(
            isinstance(sample.get(k), list)
            and len(sample[k]) == 6
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in sample[k])
            for k in ("flange", "target")
        )
        if not ok:
            problems.append(Problem(str(path), line, col, f"samples[{i}] needs flange and target, 6 numbers each"))
            continue
        flanges.append(ur_to_pose(sample["flange"]))
        targets.append(ur_to_pose(sample["target"]))
    if problems:
        raise InputError(problems)
    return flanges, targets


@click.command("hand-eye")
@click.argument("samples", type=click.Path(path_type=Path, dir_okay=False))
def hand_eye_command(samples: Path) -> None:
    """Hand-eye calibration from SAMPLES.yaml; prints the cell file's camera.hand_eye block.

    SAMPLES.yaml: ``samples: [{flange: [x, y, z, rx, ry, rz], target: [...]}, ...]``, the flange pose in
    the robot base frame (UR pose vector) and the calibration target's pose in the camera frame.
    """
    flanges, targets = _samples(samples)
    try:
        X = calibrate_hand_eye(flanges, targets)
    except ValueError as exc:
        raise InputError(Problem(str(samples), 1, 1, str(exc))) from None
    world_target = [G @ X @ C for G, C in zip(flanges, targets, strict=True)]
    spread = max(float(np.linalg.norm(T[:3, 3] - world_target[0][:3, 3])) for T in world_target)
    rpy = Rotation.from_matrix(X[:3, :3]).as_euler("xyz", degrees=True)
    click.echo("camera:\n  hand_eye:")
    click.echo(f"    position: [{', '.join(f'{v:.5f}' for v in X[:3, 3])}]")
    click.echo(f"    rpy_deg: [{', '.join(f'{v:.3f}' for v in rpy)}]")
    click.echo(f"# target position spread over the samples: {spread * 1000:.1f} mm")
