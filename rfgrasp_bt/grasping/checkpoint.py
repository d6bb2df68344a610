"""Checkpoints: a dict of tensors plus plain metadata, written atomically, read with ``weights_only=True``.

A checkpoint never contains pickled Python objects, so loading one cannot run code. It also carries
a SHA-256 digest of its weights: a file whose weights were edited after saving is refused, as is
anything that is not such a checkpoint (a pickle of arbitrary objects, a truncated file, text).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import torch

from ..errors import InputError, Problem
from .network import GraspQNetwork, NetworkConfig

__all__ = ["FORMAT", "CheckpointError", "save_checkpoint", "load_checkpoint", "load_network", "weights_digest"]

FORMAT = "rfgrasp_bt.grasp_q/1"
ATTENTIONS = ("rf", "color")


class CheckpointError(InputError):
    """A file that is not a valid grasp-network checkpoint (reported as ``path:1:1: why``)."""

    def __init__(self, path: str | Path, message: str) -> None:
        super().__init__(Problem(str(path), 1, 1, message))


def weights_digest(state_dict: dict[str, torch.Tensor]) -> str:
    """SHA-256 over the parameter names, shapes, dtypes and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(state_dict):
        tensor = state_dict[name].detach().cpu().contiguous()
        digest.update(f"{name}:{tuple(tensor.shape)}:{tensor.dtype};".encode())
        digest.update(tensor.numpy().tobytes() if tensor.dtype != torch.bfloat16 else tensor.float().numpy().tobytes())
    return digest.hexdigest()


def save_checkpoint(
    path: str | Path,
    network: GraspQNetwork,
    attention: str,
    iteration: int,
    optimizer: torch.optim.Optimizer | None = None,
    metadata: dict[str, Any] | None = None,
) -> Path:
    """Write a checkpoint atomically (temporary file in the same folder, then ``os.replace``)."""
    if attention not in ATTENTIONS:
        raise ValueError(f"attention must be one of {ATTENTIONS}, got {attention!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {name: tensor.detach().cpu().clone() for name, tensor in network.state_dict().items()}
    payload: dict[str, Any] = {
        "format": FORMAT,
        "attention": attention,
        "network": network.config.to_dict(),
        "iteration": int(iteration),
        "state_dict": state,
        "sha256": weights_digest(state),
        "metadata": dict(metadata or {}),
    }
    if optimizer is not None:
        payload["optimizer"] = optimizer.state_dict()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        torch.save(payload, tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read and validate a checkpoint; :class:`CheckpointError` says why a file is refused."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(path, "no such checkpoint file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(path, f"refused: not a weights-only checkpoint ({first})") from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, ValueError, OSError) as exc:
        raise CheckpointError(path, f"unreadable checkpoint: {type(exc).__name__}: {exc}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(path, f"not a grasp-network checkpoint (expected format {FORMAT!r})")
    state = payload.get("state_dict")
    if not isinstance(state, dict) or not all(isinstance(t, torch.Tensor) for t in state.values()):
        raise CheckpointError(path, "checkpoint has no tensor state_dict")
    if payload.get("attention") not in ATTENTIONS:
        raise CheckpointError(path, f"unknown attention {payload.get('attention')!r}")
    if weights_digest(state) != payload.get("sha256"):
        raise CheckpointError(path, "weights do not match their SHA-256 digest: the file was modified")
    try:
        NetworkConfig(**payload["network"])
    except (TypeError, ValueError) as exc:
        raise CheckpointError(path, f"bad network configuration: {exc}") from None
    return payload


def load_network(path: str | Path) -> tuple[GraspQNetwork, dict[str, Any]]:
    """A network in evaluation mode with the checkpoint's weights, and the checkpoint payload."""
    payload = load_checkpoint(path)
    network = GraspQNetwork(NetworkConfig(**payload["network"]))
    try:
        network.load_state_dict(payload["state_dict"])
    except RuntimeError as exc:
        raise CheckpointError(path, f"weights do not fit the network: {str(exc).splitlines()[0]}") from None
    network.eval()
    return network, payload
