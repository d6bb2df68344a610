"""DenseNet-121 feature trunk (Huang et al. 2017), written here because torchvision is not installed.

Same layout as torchvision's ``densenet121().features`` (growth 32, blocks 6-12-24-16, bottleneck 4,
compression 0.5, 1024 output channels, stride 32), so VPG-style two-stream networks can be built
without it. No pretrained weights: the paper fine-tuned VPG's ImageNet-initialised trunks, and
neither those nor ImageNet weights can be downloaded here, so this trunk starts from random
initialisation. It is an option for GPU runs; on this CPU it is far too slow to train (see
``benchmarks/bench_grasping.py``).
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["DenseNet121Trunk"]


class _DenseLayer(nn.Module):
    def __init__(self, in_channels: int, growth: int, bottleneck: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.BatchNorm2d(in_channels),
            nn.ReLU(inplace=True),
            nn.Conv2d(in_channels, bottleneck * growth, 1, bias=False),
            nn.BatchNorm2d(bottleneck * growth),
            nn.ReLU(inplace=True),
            nn.Conv2d(bottleneck * growth, growth, 3, padding=1, bias=False),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x, self.body(x)], 1)


def _transition(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.BatchNorm2d(in_channels),
        nn.ReLU(inplace=True),
        nn.Conv2d(in_channels, out_channels, 1, bias=False),
        nn.AvgPool2d(2, 2),
    )


class DenseNet121Trunk(nn.Module):
    """Fully convolutional DenseNet-121 features: ``(N, C, H, W) -> (N, 1024, H/32, W/32)``."""

    out_channels = 1024
    stride = 32
    #: Images per pass when deciding: all 16 rotations (its weights, not its activations, fill the cache).
    decision_batch = 16

    def __init__(self, in_channels: int = 3, growth: int = 32, blocks: tuple[int, ...] = (6, 12, 24, 16)) -> None:
        super().__init__()
        channels = 64
        layers: list[nn.Module] = [
            nn.Conv2d(in_channels, channels, 7, stride=2, padding=3, bias=False),
            nn.BatchNorm2d(channels),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(3, stride=2, padding=1),
        ]
        for index, count in enumerate(blocks):
            for _ in range(count):
                layers.append(_DenseLayer(channels, growth, bottleneck=4))
                channels += growth
            if index < len(blocks) - 1:
                layers.append(_transition(channels, channels // 2))
                channels //= 2
        layers.append(nn.BatchNorm2d(channels))
        self.features = nn.Sequential(*layers)
        assert channels == self.out_channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features(x)
