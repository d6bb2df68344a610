"""The baseline's colour attention (Sec. VI): green pixels mark the target it looks for.

The baseline (GBSP exploration + a colour-attention DQN, Yang et al. 2020) switches from exploring
to grasping once it sees more than ``ServoingConfig.baseline_green_pixels`` green pixels in its
camera frame. Green is a hue band with enough saturation and brightness that grey table, shadows
and washed-out highlights do not count.
"""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.config import ServoingConfig
from rfgrasp_bt.interfaces import CameraFrame

__all__ = ["green_mask", "count_green_pixels", "sees_green_target"]


def green_mask(
    color: np.ndarray,
    hue_range: tuple[float, float] = (75.0, 165.0),
    min_saturation: float = 0.35,
    min_value: float = 0.15,
) -> np.ndarray:
    """Boolean (H, W) mask of green pixels of an (H, W, 3) uint8 RGB image (hue in degrees)."""
    rgb = np.asarray(color, dtype=np.float32)[..., :3] / 255.0
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    value = rgb.max(axis=-1)
    chroma = value - rgb.min(axis=-1)
    saturation = np.where(value > 0, chroma / np.maximum(value, 1e-6), 0.0)
    # Hue where green is the maximum channel: 60 * ((b - r) / chroma + 2) degrees.
    hue = 60.0 * ((b - r) / np.maximum(chroma, 1e-6) + 2.0)
    green_is_max = (g >= r) & (g >= b) & (chroma > 0)
    return (
        green_is_max
        & (hue >= hue_range[0])
        & (hue <= hue_range[1])
        & (saturation >= min_saturation)
        & (value >= min_value)
    )


def count_green_pixels(frame: CameraFrame) -> int:
    """Green pixels in a camera frame's RGB image."""
    return int(np.count_nonzero(green_mask(frame.rgb)))


def sees_green_target(frame: CameraFrame, config: ServoingConfig | None = None) -> bool:
    """The baseline's switch: more than ``baseline_green_pixels`` green pixels in view."""
    config = config or ServoingConfig()
    return count_green_pixels(frame) > config.baseline_green_pixels
