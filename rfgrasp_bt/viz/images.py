"""Scalar maps as images a 2D view draws: a colour-mapped RGBA layer, transparent where the map is low.

rerun draws ``Tensor`` data only in a tensor view, never over another image, so the RF kernel and
the Q map are turned into RGBA images here and stacked over the crop's colour image.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

__all__ = ["overlay"]


def overlay(values: np.ndarray, colormap: str = "turbo", max_alpha: float = 0.75) -> np.ndarray:
    """(H, W, 4) uint8: ``values`` normalised to [0, 1], coloured, alpha rising with the value."""
    values = np.asarray(values, dtype=float)
    finite = np.isfinite(values)
    low, high = (values[finite].min(), values[finite].max()) if finite.any() else (0.0, 1.0)
    scaled = np.where(finite, (values - low) / max(high - low, 1e-12), 0.0)
    rgba = colormaps[colormap](scaled)
    rgba[..., 3] = max_alpha * np.sqrt(scaled)
    return (255 * rgba).astype(np.uint8)
