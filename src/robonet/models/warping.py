"""Bilinear backward warping of images (or any image-shaped maps) by a dense flow field.

Convention: ``flow`` is (B, 2, H, W) in pixels, channel 0 = x (right), channel 1 = y (down).
Output pixel ``p`` samples the input at ``p + flow[p]`` (backward warping), so moving content
right by 3 pixels takes ``flow_x = -3`` everywhere.

Mass: backward warping by a uniform translation keeps the sum of a map exactly away from the
borders (the four bilinear weights of every source pixel add up to one across the output),
but a non-uniform flow can spread or gather mass, and content sampled from outside the frame
is zero. Designated-pixel probability maps are therefore renormalised after each step with
:func:`normalize_maps`; mass that leaves the frame entirely is lost and the map stays zero.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def _grid(x: Tensor, y: Tensor, h: int, w: int) -> Tensor:
    """Pixel coordinates (columns ``x``, rows ``y``, same shape) of an H x W image as a
    ``grid_sample`` grid (..., 2): align_corners=True maps pixel centres 0 and W-1 to -1 and
    +1 exactly."""
    return torch.stack([x * (2.0 / max(w - 1, 1)) - 1.0, y * (2.0 / max(h - 1, 1)) - 1.0], dim=-1)


def flow_to_grid(flow: Tensor) -> Tensor:
    """Sampling grid (B, H, W, 2) in ``grid_sample``'s [-1, 1] units for a pixel ``flow``."""
    b, _, h, w = flow.shape
    ys = torch.arange(h, device=flow.device, dtype=flow.dtype)
    xs = torch.arange(w, device=flow.device, dtype=flow.dtype)
    base_y, base_x = torch.meshgrid(ys, xs, indexing="ij")
    return _grid(base_x + flow[:, 0], base_y + flow[:, 1], h, w)


def sample(images: Tensor, grid: Tensor, padding_mode: str = "border") -> Tensor:
    """Bilinearly sample ``images`` (B, C, H, W) at ``grid`` from :func:`flow_to_grid`."""
    return F.grid_sample(
        images, grid.to(images.dtype), mode="bilinear", padding_mode=padding_mode,
        align_corners=True,
    )


def glimpses(images: Tensor, centres: Tensor, size: int) -> Tensor:
    """(B, M, C, size, size) patches of ``images`` (B, C, H, W), one centred on each of the
    (row, col) ``centres`` (B, M, 2) at the images' own pixel pitch; outside the frame, zeros."""
    b, c, h, w = images.shape
    m = centres.shape[1]
    offsets = torch.arange(size, device=images.device, dtype=centres.dtype) - (size - 1) / 2
    rows = (centres[..., 0, None, None] + offsets.view(1, 1, size, 1)).expand(b, m, size, size)
    cols = (centres[..., 1, None, None] + offsets.view(1, 1, 1, size)).expand(b, m, size, size)
    patches = sample(images, _grid(cols, rows, h, w).flatten(1, 2), "zeros")  # (B, C, M * size, size)
    return patches.view(b, c, m, size, size).transpose(1, 2)


def warp(images: Tensor, flow: Tensor, padding_mode: str = "border") -> Tensor:
    """Warp ``images`` (B, C, H, W), any C, by ``flow`` (B, 2, H, W) in pixels.

    Use ``padding_mode="border"`` for frames (edges are repeated, not blacked out) and
    ``"zeros"`` for probability maps (mass sampled from outside the frame is none).
    """
    return sample(images, flow_to_grid(flow), padding_mode)


def normalize_maps(maps: Tensor, eps: float = 1e-8) -> Tensor:
    """Rescale each (H, W) map of ``maps`` (..., H, W) to sum to one; an all-zero map stays zero."""
    total = maps.sum(dim=(-2, -1), keepdim=True)
    return maps / total.clamp_min(eps)


def resize(images: Tensor, size: tuple[int, int]) -> Tensor:
    """Bilinearly resize ``images`` (B, C, h, w) to ``size`` (H, W).

    Done channels_last whatever the input layout: PyTorch's CPU kernel is about four times
    faster that way for the few-channel maps resized here.
    """
    images = images.contiguous(memory_format=torch.channels_last)
    return F.interpolate(images, size=size, mode="bilinear", align_corners=False)


def upsample_flow(flow: Tensor, size: tuple[int, int]) -> Tensor:
    """Resize pixel flows (B, 2k, h, w), k stacked (x, y) fields, to ``size``, rescaling vectors."""
    h, w = flow.shape[-2:]
    scale = flow.new_tensor([size[1] / w, size[0] / h]).repeat(flow.shape[1] // 2)
    return resize(flow, size) * scale.view(1, -1, 1, 1)
