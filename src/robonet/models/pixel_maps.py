"""Designated-pixel probability maps: made from points, read back as expected positions.

The predictor transports such maps through its own warps and masks; the planner scores them,
and training can supervise them where the data carries the truth (``robonet.data.tracks``).
"""

from __future__ import annotations

import torch
from torch import Tensor


def point_maps(pixels: Tensor, size: tuple[int, int]) -> Tensor:
    """Maps with all mass on each (row, col) of ``pixels`` (..., M, 2), shaped (..., M, H, W).

    The mass is split bilinearly among the four nearest pixels, so the map's expected
    position is the sub-pixel point itself (clamped into the frame).
    """
    h, w = size
    lead = pixels.shape[:-1]
    flat = pixels.reshape(-1, 2).float()
    rows = flat[:, 0].clamp(0, h - 1)
    cols = flat[:, 1].clamp(0, w - 1)
    # The lower corner stays one short of the edge so that its +1 neighbour exists.
    r0, c0 = rows.floor().long().clamp(0, max(h - 2, 0)), cols.floor().long().clamp(0, max(w - 2, 0))
    fr, fc = rows - r0, cols - c0
    maps = torch.zeros(flat.shape[0], h * w, device=pixels.device)
    for dr, wr in ((0, 1 - fr), (1, fr)):
        for dc, wc in ((0, 1 - fc), (1, fc)):
            index = ((r0 + dr).clamp(max=h - 1) * w + (c0 + dc).clamp(max=w - 1)).view(-1, 1)
            maps.scatter_add_(1, index, (wr * wc).view(-1, 1))
    return maps.view(*lead, h, w)


def expected_pixels(maps: Tensor) -> Tensor:
    """(..., 2) expected (row, col) of maps (..., H, W)."""
    h, w = maps.shape[-2:]
    mass = maps.sum(dim=(-2, -1)).clamp_min(1e-12)
    rows = (maps.sum(dim=-1) * torch.arange(h, dtype=maps.dtype, device=maps.device)).sum(-1) / mass
    cols = (maps.sum(dim=-2) * torch.arange(w, dtype=maps.dtype, device=maps.device)).sum(-1) / mass
    return torch.stack([rows, cols], dim=-1)
