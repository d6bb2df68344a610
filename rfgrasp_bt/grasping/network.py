"""The grasp Q network of RF-Grasp (Sec. V-B, Fig. 3): two fully convolutional streams and RF attention.

Inputs are the 11 x 11 cm crops around the attention centre (the RF tag, or the green blob for the
colour baseline): the colour height map, the depth height map, and the attention kernel (the RF
kernel, or the baseline's green mask). Stream 1 sees the colour crop; stream 2 sees the depth crop
twice plus the kernel. Their features are concatenated, two 1x1 convolutions make a pixel-wise Q map,
and the kernel multiplies that last layer, so grasps far from the tag score low.

Each of the 16 rotations is a separate image of one batch through the streams (the crop is padded so
that every rotation keeps the whole crop, rotated, predicted on, and rotated back). Q values pass through a
scaled sigmoid: returns are in [0, 1 / (1 - discount)], and a positive Q keeps the kernel's
multiplication a preference for the tag's vicinity rather than a sign flip.

The trunk is configurable: ``"compact"`` (a small strided FCN, the CPU default that trains here) or
``"densenet121"`` (the paper's trunk, randomly initialised: see :mod:`.densenet`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .densenet import DenseNet121Trunk
from .rotations import rotate, rotate_back, rotation_angles

__all__ = ["NetworkConfig", "CompactTrunk", "GraspQNetwork", "TRUNKS"]

TRUNKS = ("compact", "densenet121")
_COLOR_MEAN = (0.485, 0.456, 0.406)
_COLOR_STD = (0.229, 0.224, 0.225)
#: Height normalisation (m): VPG's depth statistics for table-top blocks.
_HEIGHT_MEAN = 0.01
_HEIGHT_STD = 0.03


@dataclass(frozen=True)
class NetworkConfig:
    """What fixes a network's shape; stored in every checkpoint so a policy rebuilds the same net."""

    trunk: str = "compact"
    crop_pixels: int = 55
    rotations: int = 16
    discount: float = 0.2
    head_channels: int = 64

    def __post_init__(self) -> None:
        if self.trunk not in TRUNKS:
            raise ValueError(f"unknown trunk {self.trunk!r}; choose one of {', '.join(TRUNKS)}")

    @property
    def q_max(self) -> float:
        """The largest discounted return when every reward is at most 1."""
        return 1.0 / (1.0 - self.discount)

    @property
    def padded_pixels(self) -> int:
        """Side of the padded input: at least the crop's diagonal, padded equally on both sides.

        Equal padding keeps the crop's centre the image centre, so a quarter turn of the scene is
        exactly a shift of 8 rotations (tested).
        """
        margin = math.ceil((self.crop_pixels * math.sqrt(2.0) - self.crop_pixels) / 2)
        return self.crop_pixels + 2 * margin

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


class CompactTrunk(nn.Module):
    """Five 3x3 conv layers, stride 4, GroupNorm (batch-size independent: training uses batches of 1)."""

    stride = 4
    #: Images per pass when deciding: four 79 x 79 inputs keep a layer's activations (3 MB) in cache.
    decision_batch = 4

    def __init__(self, in_channels: int = 3, widths: tuple[int, ...] = (32, 64, 64, 96, 96)) -> None:
        super().__init__()
        strides = (1, 2, 1, 2, 1)
        dilations = (1, 1, 1, 1, 2)
        layers: list[nn.Module] = []
        channels = in_channels
        for width, stride, dilation in zip(widths, strides, dilations, strict=True):
            layers += [
                nn.Conv2d(channels, width, 3, stride=stride, padding=dilation, dilation=dilation, bias=False),
                nn.GroupNorm(8, width),
                nn.ReLU(inplace=True),
            ]
            channels = width
        self.features = nn.Sequential(*layers)
        self.out_channels = channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features(x)


def _make_trunk(name: str) -> nn.Module:
    return DenseNet121Trunk(3) if name == "densenet121" else CompactTrunk(3)


class GraspQNetwork(nn.Module):
    """Pixel-wise grasp Q values for every rotation of an attention crop."""

    def __init__(self, config: NetworkConfig | None = None) -> None:
        super().__init__()
        self.config = config or NetworkConfig()
        self.color_stream = _make_trunk(self.config.trunk)
        self.depth_stream = _make_trunk(self.config.trunk)
        features = 2 * self.color_stream.out_channels
        self.head = nn.Sequential(
            nn.ReLU(),
            nn.Conv2d(features, self.config.head_channels, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(self.config.head_channels, 1, 1),
        )
        self.register_buffer("angles", rotation_angles(self.config.rotations), persistent=False)
        self.register_buffer("color_mean", torch.tensor(_COLOR_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("color_std", torch.tensor(_COLOR_STD).view(1, 3, 1, 1), persistent=False)

    def forward(
        self,
        color: torch.Tensor,
        height: torch.Tensor,
        kernel: torch.Tensor,
        rotations: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Q maps ``(N, R, crop, crop)`` for crops ``color (N,3,c,c)`` in [0, 1], ``height``/``kernel (N,1,c,c)``.

        ``rotations`` (indices) restricts the passes to some rotations: training needs only the
        executed one. The kernel multiplies the output in the crop's own frame.
        """
        crop = self.config.crop_pixels
        if color.shape[-2:] != (crop, crop):
            raise ValueError(f"expected {crop}x{crop} crops, got {tuple(color.shape[-2:])}")
        indices = torch.arange(self.config.rotations) if rotations is None else rotations.long()
        n, r = color.shape[0], int(indices.numel())
        before = after = (self.config.padded_pixels - crop) // 2

        color_in = (color - self.color_mean) / self.color_std
        height_in = (height - _HEIGHT_MEAN) / _HEIGHT_STD
        depth_in = torch.cat([height_in, height_in, kernel], 1)
        stacked = F.pad(torch.cat([color_in, depth_in], 1), (before, after, before, after))
        angles = self.angles[indices].repeat(n)
        rotated = rotate(stacked.repeat_interleave(r, 0), angles)
        if torch.is_grad_enabled():
            logits = self._logits(rotated)
        else:
            # Decisions (no autograd): oneDNN's channels-last convolutions are 1.2-1.5x faster here, and the
            # compact trunk's few rotations per pass keep each layer's activations in cache (1.2-1.3x); both
            # give the same maps to float rounding (benchmarks/bench_grasping.py). Training: NCHW, one pass.
            rotated = rotated.contiguous(memory_format=torch.channels_last)
            batch = self.color_stream.decision_batch
            logits = torch.cat([self._logits(part) for part in rotated.split(batch)])
        logits = F.interpolate(logits, size=stacked.shape[-2:], mode="bilinear", align_corners=False)
        q = torch.sigmoid(logits) * self.config.q_max
        q = rotate_back(q, angles)[:, 0, before : before + crop, before : before + crop]
        return q.view(n, r, crop, crop) * kernel

    def _logits(self, rotated: torch.Tensor) -> torch.Tensor:
        """Both streams and the head over a batch of rotated (colour, depth) inputs."""
        features = torch.cat([self.color_stream(rotated[:, :3]), self.depth_stream(rotated[:, 3:])], 1)
        return self.head(features)
