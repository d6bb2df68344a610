"""Grasp decisions: the trained Q network (RF or colour attention), or a clearly named heuristic.

``decide`` picks the (rotation, row, col) with the highest Q over all 16 rotations (epsilon-greedy
when exploring, for training), and turns it into a world grasp point and jaw yaw.
Grasps that already failed in this run (:class:`TriedGrasp`) are suppressed before the argmax, as the
"already-tried" suppression of Yang et al. 2020: each multiplies the Q maps of its own and the
neighbouring rotations by a factor that dips towards 0 in a Gaussian around its world point, so a
grasp that failed in an unchanged scene is not repeated.
The heuristic policy (``"heuristic"``: an ablation and a fallback, no learning) grasps the highest
point under the attention kernel and closes the jaws across the local object's narrow axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import torch

from ..config import GraspingConfig
from ..perception.heightmap import HeightMaps
from .checkpoint import load_network
from .network import GraspQNetwork
from .observation import AttentionCrop, pixel_to_grasp, rotation_to_yaw
from .rotations import rotation_angles
from .trainer import to_tensors

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = [
    "POLICIES",
    "GraspDecision",
    "GraspPolicy",
    "TriedGrasp",
    "shipped_model_path",
    "load_policy",
    "suppress_tried",
]

POLICIES = ("rf", "color", "heuristic")


@dataclass(frozen=True)
class GraspDecision:
    rotation: int
    row: int
    col: int
    q_value: float
    q_map: np.ndarray  # (c, c) Q map of the chosen rotation
    position: np.ndarray  # (3,) world grasp point
    yaw: float  # world yaw of the jaw-closing direction
    explored: bool = False
    #: False when no candidate passed :meth:`GraspPolicy.decide`'s ``feasible`` check and this is the best anyway.
    feasible: bool = True


@dataclass(frozen=True)
class TriedGrasp:
    """A grasp that failed: its world (x, y), the rotation index it used, whether it was taken with the
    wrist over a box's edge (the next grasp of the target then keeps the wrist clear), and whether it lifted
    the item but lost it on the way (``slipped``: the jaws' direction, not the spot, is what failed)."""

    xy: np.ndarray
    rotation: int
    wrist_over_edge: bool = False
    slipped: bool = False


#: Rotations either side of a slipped grasp's that are suppressed, and the world radius (std, m) around it:
#: an item that slid out between the jaws slides out of them along nearby directions anywhere on it too.
SLIPPED_NEIGHBOURS = 3
SLIPPED_STD = 0.03


def suppress_tried(
    q: np.ndarray,
    crop: HeightMaps,
    tried: Sequence[TriedGrasp],
    std: float = 0.015,
    neighbours: int = 1,
) -> np.ndarray:
    """``q`` (R, c, c) with earlier failed grasps suppressed (deterministic; ``q`` is not changed).

    For each tried grasp, the maps of its rotation and of ``neighbours`` rotations either side (the
    rotations wrap around a half turn) are pulled towards the maps' minimum by ``1 - exp(-d^2 / 2 std^2)``,
    ``d`` the cell's world distance to the tried point: the tried cell itself drops to the minimum,
    cells a few ``std`` away keep their value. Pulling towards the minimum (rather than scaling by the
    factor) keeps the ranking right when Q values are negative.
    """
    if not tried:
        return q
    rows, cols = np.indices(q.shape[1:])
    cells_xy = crop.pixel_to_world(np.stack([rows, cols], axis=-1))
    floor = float(q.min())
    out = q.astype(np.float64, copy=True)
    count = q.shape[0]
    for grasp in tried:
        spread = SLIPPED_STD if grasp.slipped else std
        d2 = np.sum((cells_xy - np.asarray(grasp.xy, dtype=float)[:2]) ** 2, axis=-1)
        factor = 1.0 - np.exp(-d2 / (2.0 * spread**2))
        reach = SLIPPED_NEIGHBOURS if grasp.slipped else neighbours
        for offset in range(-reach, reach + 1):
            r = (grasp.rotation + offset) % count
            out[r] = floor + (out[r] - floor) * factor
    return out.astype(q.dtype)


def shipped_model_path(attention: str) -> Path:
    """The model shipped in ``rfgrasp_bt/models`` for an attention kind (``rf`` or ``color``)."""
    return Path(str(resources.files("rfgrasp_bt") / "models" / f"grasp_{attention}.pt"))


class GraspPolicy:
    """A network-backed (``rf``/``color``) or heuristic policy over attention crops."""

    def __init__(
        self, kind: str, network: GraspQNetwork | None = None, config: GraspingConfig = PAPER_GRASPING
    ) -> None:
        if kind not in POLICIES:
            raise ValueError(f"unknown grasp policy {kind!r}; choose one of {', '.join(POLICIES)}")
        if kind != "heuristic" and network is None:
            raise ValueError(f"policy {kind!r} needs a network")
        self.kind = kind
        self.network = network
        self.config = config
        self.angles = rotation_angles(config.rotations).numpy()

    @torch.inference_mode()
    def q_maps(self, attention: AttentionCrop) -> np.ndarray:
        """``(R, c, c)`` Q values (heuristic: a score map with the same layout)."""
        if self.network is None:
            return self._heuristic_maps(attention)
        self.network.eval()
        return self.network(*to_tensors([attention.observation]))[0].numpy()

    def decide(
        self,
        attention: AttentionCrop,
        epsilon: float = 0.0,
        rng: np.random.Generator | None = None,
        tried: Sequence[TriedGrasp] = (),
        feasible: Callable[[GraspDecision], bool] | None = None,
        max_candidates: int = 120,
        q_maps: np.ndarray | None = None,
    ) -> GraspDecision:
        """The best grasp, or a random one with probability ``epsilon``; ``tried`` grasps are suppressed.

        With ``feasible`` (a check the network cannot make from its crop: the arm's reach, the palm
        clearing what lies beyond the crop), the best grasp that passes it: each rejected candidate is
        suppressed like a tried grasp, up to ``max_candidates``; if none passes, the best one anyway, marked
        ``feasible=False`` (training learns from it; a skill on a robot does not execute it).
        ``q_maps``: :meth:`q_maps` of ``attention`` computed already (in a worker, while the tree ticked).
        """
        q = suppress_tried(self.q_maps(attention) if q_maps is None else q_maps, attention.crop, tried)
        if epsilon > 0 and rng is not None and rng.random() < epsilon:
            return self._decision(attention, q, *self._explore(attention, rng), explored=True)
        best = self._decision(attention, q, *np.unravel_index(int(np.argmax(q)), q.shape))
        if feasible is None:
            return best
        candidate = best
        for _ in range(max_candidates):
            if feasible(candidate):
                return candidate
            q = suppress_tried(q, attention.crop, [TriedGrasp(candidate.position[:2].copy(), candidate.rotation)])
            candidate = self._decision(attention, q, *np.unravel_index(int(np.argmax(q)), q.shape))
        return replace(best, feasible=False)

    def _decision(
        self, attention: AttentionCrop, q: np.ndarray, rotation: int, row: int, col: int, explored: bool = False
    ) -> GraspDecision:
        rotation, row, col = int(rotation), int(row), int(col)
        yaw = rotation_to_yaw(float(self.angles[rotation]))
        return GraspDecision(
            rotation=rotation,
            row=row,
            col=col,
            q_value=float(q[rotation, row, col]),
            q_map=q[rotation],
            position=pixel_to_grasp(attention.crop, row, col, yaw=yaw),
            yaw=yaw,
            explored=explored,
        )

    def _explore(self, attention: AttentionCrop, rng: np.random.Generator) -> tuple[int, int, int]:
        """A random action on something: cells weighted by the kernel where the map shows an object."""
        obs = attention.observation
        weights = obs.kernel * (obs.height > 0.005) + 1e-6 * obs.kernel
        flat = weights.ravel() / weights.sum()
        cell = int(rng.choice(flat.size, p=flat))
        row, col = divmod(cell, obs.kernel.shape[1])
        return int(rng.integers(len(self.angles))), row, col

    def _heuristic_maps(self, attention: AttentionCrop) -> np.ndarray:
        obs = attention.observation
        score = obs.kernel * np.clip(obs.height / 0.05, 0.0, 1.0)
        row, col = np.unravel_index(int(np.argmax(score)), score.shape)
        # Jaws close across the object's narrow axis: the minor principal axis of the cells of similar
        # height around the chosen cell.
        top = obs.height[row, col]
        near = (np.abs(obs.height - top) < 0.01) & (obs.height > 0.005)
        rows, cols = np.nonzero(near)
        keep = (np.abs(rows - row) <= 20) & (np.abs(cols - col) <= 20)
        rows, cols = rows[keep], cols[keep]
        rotation = 0
        if len(rows) >= 3:
            cov = np.cov(np.stack([cols, rows]).astype(float))
            values, vectors = np.linalg.eigh(cov)
            d_col, d_row = vectors[:, 0]
            angle = math.atan2(d_row, d_col) % math.pi
            rotation = int(np.argmin(np.abs(np.angle(np.exp(2j * (self.angles - angle))))))
        maps = np.zeros((len(self.angles), *score.shape), dtype=np.float32)
        maps[:] = score * 0.5
        maps[rotation] = score
        return maps


def load_policy(
    kind: str, model_path: str | Path | None = None, config: GraspingConfig = PAPER_GRASPING
) -> GraspPolicy:
    """A policy by name; ``rf``/``color`` load ``model_path`` or the shipped model (weights only)."""
    if kind == "heuristic":
        return GraspPolicy("heuristic", config=config)
    if kind not in POLICIES:
        raise ValueError(f"unknown grasp policy {kind!r}; choose one of {', '.join(POLICIES)}")
    path = Path(model_path) if model_path else shipped_model_path(kind)
    network, payload = load_network(path)
    if payload["attention"] != kind:
        raise ValueError(f"{path}: a {payload['attention']!r}-attention model cannot run policy {kind!r}")
    return GraspPolicy(kind, network, config)
