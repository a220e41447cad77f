"""Building blocks of the video predictor: warping, CDNA, compositing, ConvLSTM, schedule."""

from __future__ import annotations

import math

import pytest

torch = pytest.importorskip("torch")

from robonet.models import (  # noqa: E402
    ConvLSTMCell,
    apply_cdna,
    composite,
    inverse_sigmoid,
    l1_loss,
    l2_loss,
    normalize_kernels,
    normalize_maps,
    upsample_flow,
    warp,
)


def _translation(batch: int, h: int, w: int, dx: float, dy: float) -> torch.Tensor:
    """The backward-warping flow that moves content by (+dx, +dy) pixels."""
    flow = torch.empty(batch, 2, h, w)
    flow[:, 0] = -dx
    flow[:, 1] = -dy
    return flow


def _one_hot(h: int, w: int, y: int, x: int) -> torch.Tensor:
    m = torch.zeros(1, 1, h, w)
    m[0, 0, y, x] = 1.0
    return m


def _centroid(m: torch.Tensor) -> tuple[float, float]:
    h, w = m.shape[-2:]
    ys = torch.arange(h, dtype=m.dtype).view(-1, 1)
    xs = torch.arange(w, dtype=m.dtype).view(1, -1)
    total = m.sum()
    return float((m * ys).sum() / total), float((m * xs).sum() / total)


def test_integer_translation_moves_image_exactly():
    image = torch.rand(2, 3, 12, 16, generator=torch.Generator().manual_seed(0))
    moved = warp(image, _translation(2, 12, 16, dx=3, dy=-2))
    # Content at (y, x) appears at (y - 2, x + 3); compare the region that stays in view.
    # float32 grid arithmetic leaves up to ~2e-6 (seen over 200 random images), hence 1e-5.
    assert torch.allclose(moved[:, :, :10, 3:], image[:, :, 2:, :13], atol=1e-5)


@pytest.mark.parametrize(("dx", "dy"), [(3.0, 0.0), (-2.0, 4.0), (1.5, -0.25), (0.3, 0.7)])
def test_translation_moves_one_hot_map_and_keeps_its_mass(dx, dy):
    m = _one_hot(24, 32, y=10, x=14)
    moved = warp(m, _translation(1, 24, 32, dx, dy), padding_mode="zeros")
    assert moved.sum().item() == pytest.approx(1.0, abs=1e-5)
    cy, cx = _centroid(moved)
    assert cy == pytest.approx(10 + dy, abs=1e-4)
    assert cx == pytest.approx(14 + dx, abs=1e-4)


def test_map_warped_with_the_image_moves_alike():
    image = torch.zeros(1, 3, 24, 32)
    image[:, :, 8:12, 10:14] = 1.0
    m = _one_hot(24, 32, y=9, x=11)
    flow = _translation(1, 24, 32, dx=5, dy=2)
    moved_image = warp(image, flow)
    moved_map = warp(m, flow, padding_mode="zeros")
    assert moved_image[0, 0, 11, 16] == 1.0
    assert moved_map[0, 0, 11, 16] == 1.0
    assert moved_image[0, 0, 9, 11] == 0.0


def test_mass_lost_at_the_border_is_restored_by_renormalising():
    m = torch.zeros(1, 1, 12, 16)
    m[0, 0, 5, 0] = 0.5
    m[0, 0, 5, 1] = 0.5
    moved = warp(m, _translation(1, 12, 16, dx=-1.5, dy=0), padding_mode="zeros")
    assert moved.sum().item() == pytest.approx(0.25, abs=1e-6)  # most of it left the frame
    kept = normalize_maps(moved)
    assert kept.sum().item() == pytest.approx(1.0, abs=1e-6)
    assert normalize_maps(torch.zeros(1, 1, 4, 4)).sum().item() == 0.0


def test_warp_handles_any_channel_count_and_identity():
    maps = torch.rand(3, 7, 8, 8)
    assert torch.allclose(warp(maps, torch.zeros(3, 2, 8, 8)), maps, atol=1e-6)


def test_upsampled_uniform_flow_is_rescaled_to_pixels():
    flow = _translation(1, 6, 8, dx=1.0, dy=-0.5)
    up = upsample_flow(flow, (24, 32))
    assert up.shape == (1, 2, 24, 32)
    assert torch.allclose(up[:, 0], torch.full((1, 24, 32), -4.0))
    assert torch.allclose(up[:, 1], torch.full((1, 24, 32), 2.0))


def test_cdna_shift_kernel_moves_content_and_keeps_mass():
    raw = torch.zeros(2, 1, 3, 3)
    raw[:, 0, 1, 0] = 1.0  # tap at dx = -1: output(x) = input(x - 1), content moves right
    kernels = normalize_kernels(raw)
    assert torch.allclose(kernels.sum(dim=(-2, -1)), torch.ones(2, 1))
    m = torch.cat([_one_hot(8, 8, 4, 3), _one_hot(8, 8, 2, 5)])
    out = apply_cdna(m, kernels)
    assert out.shape == (2, 1, 1, 8, 8)
    assert out[0, 0, 0, 4, 4] == pytest.approx(1.0, abs=1e-6)
    assert out[1, 0, 0, 2, 6] == pytest.approx(1.0, abs=1e-6)
    assert out.sum().item() == pytest.approx(2.0, abs=1e-5)


def test_composite_is_a_per_pixel_convex_mix():
    candidates = torch.stack([torch.zeros(1, 3, 4, 4), torch.ones(1, 3, 4, 4)], dim=1)
    masks = torch.zeros(1, 2, 4, 4)
    masks[:, 0, :2] = 1.0
    masks[:, 1, 2:] = 1.0
    out = composite(candidates, masks)
    assert out.shape == (1, 3, 4, 4)
    assert out[:, :, :2].eq(0).all() and out[:, :, 2:].eq(1).all()


def test_convlstm_cell_keeps_size_and_carries_state():
    cell = ConvLSTMCell(5, 6)
    x = torch.rand(2, 5, 8, 8)
    h, state = cell(x)
    assert h.shape == (2, 6, 8, 8)
    h2, _ = cell(x, state)
    assert not torch.allclose(h, h2)


def test_inverse_sigmoid_schedule_falls_from_one_to_zero():
    assert inverse_sigmoid(0, k=900) == pytest.approx(900 / 901)
    assert inverse_sigmoid(int(900 * math.log(900)), k=900) == pytest.approx(0.5, abs=1e-3)
    assert inverse_sigmoid(10**9) == 0.0
    assert inverse_sigmoid(100) > inverse_sigmoid(5000)


def test_losses():
    a, b = torch.zeros(2, 3), torch.full((2, 3), 0.5)
    assert l1_loss(a, b).item() == pytest.approx(0.5)
    assert l2_loss(a, b).item() == pytest.approx(0.25)


def test_pyramid_l1_grows_with_the_misalignment_where_l1_is_flat():
    """A thin line predicted 1, 2 or 3 px off: plain L1 is the same for every miss, the
    pyramid still tells a near miss from a far one (what gives a warp its gradient)."""
    from robonet.models.losses import l1_loss, pyramid_l1

    target = torch.zeros(1, 1, 3, 32, 32)
    target[..., 16] = 1.0
    misses = []
    for shift in (1, 2, 3):
        predicted = torch.roll(target, shift, dims=-1)
        misses.append((l1_loss(predicted, target).item(), pyramid_l1(predicted, target).item()))
    assert misses[0][0] == pytest.approx(misses[2][0])
    assert misses[0][1] < misses[1][1] < misses[2][1]
    assert pyramid_l1(target, target).item() == 0.0
