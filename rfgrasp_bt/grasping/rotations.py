"""The 16 gripper rotations: rotate the input, predict, rotate the Q map back (VPG's scheme).

The network only ever predicts grasps whose jaws close along the image's column axis; a grasp at
angle ``theta`` is scored by rotating the input so that direction lines up with the columns.
A parallel-jaw grasp is symmetric under a half turn, so the 16 angles span 180 degrees
(11.25 degree steps) rather than VPG's 360 (which scores each jaw direction twice).

Convention (checked by tests): in the original image, the jaw-closing direction of rotation ``k``
is the pixel vector ``(d_col, d_row) = (cos theta_k, sin theta_k)``.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

__all__ = ["rotation_angles", "rotate", "rotate_back", "jaw_direction_pixels"]


def rotation_angles(count: int) -> torch.Tensor:
    """``count`` angles evenly spread over a half turn (radians)."""
    return torch.arange(count, dtype=torch.float32) * (math.pi / count)


def _grid(angles: torch.Tensor, shape: torch.Size, inverse: bool) -> torch.Tensor:
    c, s = torch.cos(angles), torch.sin(angles)
    if inverse:
        s = -s
    zeros = torch.zeros_like(c)
    theta = torch.stack([torch.stack([c, -s, zeros], -1), torch.stack([s, c, zeros], -1)], -2)
    return F.affine_grid(theta, list(shape), align_corners=False)


def rotate(images: torch.Tensor, angles: torch.Tensor, mode: str = "bilinear") -> torch.Tensor:
    """Rotate each image ``(N, C, H, W)`` so that direction ``angles[n]`` lies along the columns.

    Output pixel ``u`` samples input position ``R(theta) u`` (about the image centre), so the output's
    column axis shows the input's ``(cos theta, sin theta)`` direction. Square images only: the
    normalised grid coordinates are isotropic only then.
    """
    if images.shape[-1] != images.shape[-2]:
        raise ValueError(f"rotate needs square images, got {tuple(images.shape[-2:])}")
    grid = _grid(angles.to(images.dtype), images.shape, inverse=False)
    return F.grid_sample(images, grid, mode=mode, padding_mode="zeros", align_corners=False)


def rotate_back(maps: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
    """Undo :func:`rotate`: bring maps predicted in the rotated frame back to the input frame."""
    grid = _grid(angles.to(maps.dtype), maps.shape, inverse=True)
    return F.grid_sample(maps, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


def jaw_direction_pixels(angle: float) -> tuple[float, float]:
    """The jaw-closing direction of a rotation as a pixel vector ``(d_col, d_row)``."""
    return (math.cos(angle), math.sin(angle))
