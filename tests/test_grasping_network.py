"""The Q network: output shape, the 16 rotations, and the RF kernel's pull toward the tag."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from rfgrasp_bt.grasping.network import GraspQNetwork, NetworkConfig
from rfgrasp_bt.grasping.observation import rotation_to_yaw
from rfgrasp_bt.grasping.rotations import rotate, rotate_back, rotation_angles
from rfgrasp_bt.perception.heightmap import rf_kernel

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def network() -> GraspQNetwork:
    torch.manual_seed(0)
    return GraspQNetwork(NetworkConfig()).eval()


def _blocks(centers: list[tuple[int, int]], size: int = 55) -> tuple[torch.Tensor, torch.Tensor]:
    """Colour and height crops with 14 x 8 px (28 x 16 mm), 4 cm tall red blocks at the given cells."""
    color = torch.full((1, 3, size, size), 0.5)
    height = torch.zeros((1, 1, size, size))
    for row, col in centers:
        height[0, 0, row - 7 : row + 7, col - 4 : col + 4] = 0.04
        color[0, :, row - 7 : row + 7, col - 4 : col + 4] = torch.tensor([0.8, 0.1, 0.1])[:, None, None]
    return color, height


def test_output_has_one_map_per_rotation_at_crop_size(network: GraspQNetwork) -> None:
    color, height = _blocks([(27, 27)])
    kernel = torch.ones_like(height)
    with torch.no_grad():
        q = network(color, height, kernel)
        some = network(color, height, kernel, torch.tensor([3, 7]))
    assert q.shape == (1, 16, 55, 55)
    assert some.shape == (1, 2, 55, 55)
    assert torch.allclose(some[0, 0], q[0, 3], atol=1e-5) and torch.allclose(some[0, 1], q[0, 7], atol=1e-5)
    assert float(q.min()) >= 0.0 and float(q.max()) <= network.config.q_max


def test_padded_input_keeps_every_rotation_of_the_crop() -> None:
    config = NetworkConfig()
    assert config.padded_pixels >= config.crop_pixels * math.sqrt(2)
    assert (config.padded_pixels - config.crop_pixels) % 2 == 0


def test_rotation_brings_the_jaw_direction_onto_the_columns() -> None:
    size = 81
    angles = rotation_angles(16)
    for k in (0, 3, 5, 8, 12):
        theta = float(angles[k])
        # A thin line through the centre along the pixel direction (d_col, d_row) = (cos, sin).
        image = torch.zeros(1, 1, size, size)
        for t in np.linspace(-30, 30, 400):
            image[0, 0, int(round(40 + t * math.sin(theta))), int(round(40 + t * math.cos(theta)))] = 1.0
        rotated = rotate(image, torch.tensor([theta]))[0, 0]
        rows = torch.nonzero(rotated > 0.3)[:, 0].float()
        assert float((rows - 40).abs().max()) <= 2.0, f"rotation {k}: line not along the columns"


def test_rotate_back_inverts_rotate_inside_the_inscribed_disk() -> None:
    yy, xx = torch.meshgrid(torch.arange(80) - 39.5, torch.arange(80) - 39.5, indexing="ij")
    image = sum(torch.exp(-((yy - r) ** 2 + (xx - c) ** 2) / (2 * 4.0**2)) for r, c in [(-12, 5), (9, -15), (3, 20)])
    image = image[None, None]
    angles = rotation_angles(16)
    restored = rotate_back(rotate(image.repeat(16, 1, 1, 1), angles), angles)
    inside = (yy**2 + xx**2) < 30**2
    assert float((restored - image)[:, 0][:, inside].abs().max()) < 0.05


def test_a_quarter_turn_of_the_scene_shifts_the_rotations_by_eight(network: GraspQNetwork) -> None:
    color, height = _blocks([(20, 30), (38, 18)])
    kernel = torch.from_numpy(rf_kernel((55, 55), np.array([25, 25]), 8.0))[None, None]
    with torch.no_grad():
        q = network(color, height, kernel)[0]
        turned = network(*(torch.rot90(t, 1, dims=(2, 3)) for t in (color, height, kernel)))[0]
    for k in range(8):
        assert torch.allclose(turned[k], torch.rot90(q[k + 8], 1, dims=(0, 1)), atol=1e-4), f"rotation {k}"


def test_yaw_of_a_rotation_follows_the_heightmap_axes() -> None:
    # Rotation 0 closes the jaws along the columns, i.e. along world y (rows run along x).
    assert rotation_to_yaw(0.0) == pytest.approx(math.pi / 2)
    assert rotation_to_yaw(math.pi / 2) == pytest.approx(0.0)


@pytest.mark.parametrize("tag_cell", [(15, 15), (40, 38)])
def test_rf_kernel_moves_the_argmax_toward_the_tag(network: GraspQNetwork, tag_cell: tuple[int, int]) -> None:
    color, height = _blocks([(15, 15), (40, 38)])
    kernel = torch.from_numpy(rf_kernel((55, 55), np.array(tag_cell), 5.0))[None, None]
    with torch.no_grad():
        flat = network(color, height, torch.ones_like(height))[0]
        attended = network(color, height, kernel)[0]

    def distance(q: torch.Tensor) -> float:
        _, row, col = np.unravel_index(int(torch.argmax(q)), q.shape)
        return math.hypot(row - tag_cell[0], col - tag_cell[1])

    assert distance(attended) <= 8.0  # within 16 mm of the tag
    assert distance(attended) <= distance(flat)


def test_densenet121_trunk_is_a_drop_in_option() -> None:
    torch.manual_seed(0)
    network = GraspQNetwork(NetworkConfig(trunk="densenet121")).eval()
    trunk_params = sum(p.numel() for p in network.color_stream.parameters())
    assert 6.9e6 < trunk_params < 7.0e6  # DenseNet-121's feature layers (torchvision: 6.95 M)
    color, height = _blocks([(27, 27)])
    with torch.no_grad():
        q = network(color, height, torch.ones_like(height), torch.tensor([0]))
    assert q.shape == (1, 1, 55, 55)


@pytest.mark.parametrize("trunk", ["compact", "densenet121"])
def test_decisions_without_autograd_give_the_training_paths_q_maps(trunk: str) -> None:
    """Without autograd the rotations run channels-last, a few per pass (faster); the maps stay the same."""
    torch.manual_seed(0)
    network = GraspQNetwork(NetworkConfig(trunk=trunk)).eval()
    color, height = _blocks([(20, 30), (35, 22)])
    kernel = torch.from_numpy(rf_kernel((55, 55), np.array([27, 27]), 8.0))[None, None]
    with torch.inference_mode():
        decided = network(color, height, kernel)
    with torch.enable_grad():
        trained_path = network(color, height, kernel).detach()
    assert torch.allclose(decided, trained_path)
