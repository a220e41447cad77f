"""Planning for where the object may be, not only where it is believed to be.

At 48x64 a push is a steep function of where the tool passes the object: paths a few pixels
apart end pixels apart, and a nudge of 0.08 px moves a push's end by 0.6 px (docs/models.md,
round 20). A planner that trusts a point prediction picks the sequence whose predicted
outcome is best, which is often one that grazes the object exactly where the model happens
to be optimistic. Scoring each sequence on the designated pixels placed at a few points
around the belief, and averaging, charges for that: a sequence costs little only if it
works wherever in that neighbourhood the object is.
"""

from __future__ import annotations

import dataclasses
import math

import torch
import torch.nn.functional as F
from torch import Tensor

from robonet.errors import ConfigError
from robonet.planning.interface import Predictor

__all__ = ["JITTER_POINTS", "JitteredPredictor", "jitter_offsets", "shift_maps"]

JITTER_POINTS = 4  # on a ring around the belief, plus the belief itself


def jitter_offsets(radius: float, points: int = JITTER_POINTS) -> Tensor:
    """(points + 1, 2) (row, col) offsets in pixels: zero first, then ``points`` evenly round a
    circle of ``radius``. Symmetric, so their mean is the belief itself."""
    if radius <= 0 or points < 2:
        raise ConfigError(f"a jitter needs a positive radius and at least 2 points, got {radius} and {points}")
    angles = torch.arange(points, dtype=torch.float64) * (2 * math.pi / points)
    ring = radius * torch.stack([torch.sin(angles), torch.cos(angles)], dim=-1)
    return torch.cat([torch.zeros(1, 2, dtype=torch.float64), ring]).float()


def shift_maps(maps: Tensor, offsets: Tensor) -> Tensor:
    """Each map (..., M, H, W) moved by each (row, col) offset (P, 2): (..., M * P, H, W),
    the P shifts of a map next to each other. Bilinear, so a map's expected position moves by
    exactly the offset while its mass stays inside the frame; what leaves the frame is lost."""
    *lead, m, h, w = maps.shape
    p = offsets.shape[0]
    flat = maps.reshape(-1, 1, h, w).repeat_interleave(p, dim=0)  # (B * M * P, 1, H, W)
    rows = torch.arange(h, dtype=maps.dtype, device=maps.device).view(1, h, 1)
    cols = torch.arange(w, dtype=maps.dtype, device=maps.device).view(1, 1, w)
    shift = offsets.to(maps.dtype).repeat(flat.shape[0] // p, 1)
    # The value at q is the map's at q - offset; align_corners=True puts pixel centres at -1 and +1.
    src_rows = (rows - shift[:, 0].view(-1, 1, 1)).expand(-1, h, w)
    src_cols = (cols - shift[:, 1].view(-1, 1, 1)).expand(-1, h, w)
    grid = torch.stack([src_cols * (2.0 / max(w - 1, 1)) - 1.0, src_rows * (2.0 / max(h - 1, 1)) - 1.0], dim=-1)
    moved = F.grid_sample(flat, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    return moved.view(*lead, m * p, h, w)


class JitteredPredictor:
    """A :class:`Predictor` whose designated pixels are each predicted from the belief and from
    ``points`` others ``radius`` pixels round it; the maps it returns are the mixture of those
    predictions (their mean), so the planner's expected-distance cost is their mean cost. What
    the planner reads of the wrapped predictor (its frame size, what it reads) passes through."""

    def __init__(self, predictor: Predictor, radius: float, points: int = JITTER_POINTS):
        self.predictor = predictor
        self.offsets = jitter_offsets(radius, points)

    @property
    def image_size(self) -> tuple[int, int]:
        return self.predictor.image_size

    @property
    def context_frames(self) -> int:
        return self.predictor.context_frames

    @property
    def reads_tool_points(self) -> bool:
        return self.predictor.reads_tool_points

    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None):
        if pixel_maps is None:
            raise ConfigError("a jittered planner needs the designated pixels' maps")
        m, p = pixel_maps.shape[1], self.offsets.shape[0]
        # Only what is given is passed on, as the planner does (a predictor may lack the arguments).
        given = {k: v for k, v in (("context_states", context_states), ("tool_points", tool_points))
                 if v is not None}
        out = self.predictor.predict(context_frames, context_actions, future_actions,
                                     pixel_maps=shift_maps(pixel_maps, self.offsets), **given)

        def fold(maps: Tensor | None) -> Tensor | None:  # (..., M * P, H, W) -> (..., M, H, W)
            return None if maps is None else maps.unflatten(-3, (m, p)).mean(-3)

        changes = {"maps": fold(out.maps)}
        for name in ("map_mass", "member_maps"):
            if getattr(out, name, None) is not None:
                value = getattr(out, name)
                changes[name] = fold(value) if name == "member_maps" else value.unflatten(-1, (m, p)).mean(-1)
        return dataclasses.replace(out, **changes)
