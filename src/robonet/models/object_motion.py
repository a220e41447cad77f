"""A model of the designated object's image motion under the commanded tool's path.

The video predictor moves the object's pixel through the same warps as the frame, and at
48x64 its pushes were off by as much as they move (docs/models.md, rounds 16-19). This model
predicts only what the pushing planner ranks by: where the object's pixel goes. Per step it
reads where the tool's footprint is before and after the step relative to the object (pixels),
how low the tool is, which way its fingers lie against the step, the object's last
displacement, and a small glimpse of the object in the current frame (its shape and size),
and adds a displacement. Everything it reads is what the
planner has: the designated pixel, the calibrated footprints of a sampled sequence, the frame.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from robonet.models.configs import ObjectMotionConfig


def object_glimpse(frames: Tensor, centres: Tensor, size: int) -> Tensor:
    """(N, C, size, size) crops of ``frames`` (N, C, H, W) around ``centres`` (N, 2) (row, col),
    rounded to the nearest pixel; outside the frame the crop is zero."""
    half = size // 2
    padded = F.pad(frames, (half, half, half, half))
    rows = centres[:, 0].round().long().clamp(0, frames.shape[-2] - 1)
    cols = centres[:, 1].round().long().clamp(0, frames.shape[-1] - 1)
    offsets = torch.arange(size, device=frames.device)
    r = (rows[:, None] + offsets)[:, :, None].expand(-1, size, size)
    c = (cols[:, None] + offsets)[:, None, :].expand(-1, size, size)
    n = torch.arange(frames.shape[0], device=frames.device)[:, None, None]
    return padded.permute(0, 2, 3, 1)[n, r, c].permute(0, 3, 1, 2)


class ObjectMotionModel(nn.Module):
    """``forward(start, footprints, glimpse)``: the object's (row, col) after each of T steps.

    ``start`` (N, 2) is the object's pixel now, ``footprints`` (N, T + 1, 4) the commanded
    tool's (row, col, lowness, heading) now and after each step
    (:data:`robonet.data.tracks.FOOTPRINT_COLUMNS`),
    ``glimpse`` (G, C, P, P) the current frame around the object (:func:`object_glimpse`), one
    per sample or G that sample i shares with every sample of the same i mod G: a planner's
    samples of one start share its glimpses, whose embedding is then computed once.

    A push does not depend on which way the table is crossed, so each step is seen in the
    frame of the tool's own motion: the object's offset from the tool along and across the
    step, the step's length, how low the tool is at both ends and the object's last
    displacement in that frame. The network answers in the same frame (along, across), plus
    a share of the last displacement kept (an object still sliding). Without this the network
    had to learn the same contact once for every direction, and 600 steps did not teach it
    even a world whose pushes are a known rule (tests/test_object_model.py). A gripper is not
    round: which way its fingers lie against the step (the heading's angle to it, as cos and
    sin of once and twice that angle) took the pushed objects' validation error from 4.2 to
    3.5 px (docs/models.md, round 22).
    The last layer starts at zero, so the untrained model leaves the object where it is."""

    def __init__(self, config: ObjectMotionConfig | None = None):
        super().__init__()
        self.config = config = config or ObjectMotionConfig()
        p = config.glimpse
        self.glimpse = nn.Sequential(
            nn.Conv2d(config.image_channels, 16, 3), nn.SiLU(), nn.Conv2d(16, 16, 3), nn.SiLU(), nn.Flatten(),
            nn.Linear(16 * (p - 4) ** 2, config.embed))
        layers: list[nn.Module] = []
        width = 11 + config.embed
        for _ in range(config.layers):
            layers += [nn.Linear(width, config.hidden), nn.SiLU()]
            width = config.hidden
        self.step = nn.Sequential(*layers, nn.Linear(width, 3))
        nn.init.zeros_(self.step[-1].weight)
        nn.init.zeros_(self.step[-1].bias)

    def forward(self, start: Tensor, footprints: Tensor, glimpse: Tensor, truth: Tensor | None = None) -> Tensor:
        """With ``truth`` (N, T, 2), where the object really was after each step, every step
        starts from the truth instead of the model's own last answer (teacher forcing): each
        returned position is then one step ahead of the truth."""
        c = self.config
        shape = self.glimpse(glimpse)
        if len(shape) != len(start):
            shape = shape.repeat(len(start) // len(shape), 1)
        position, last = start, torch.zeros_like(start)
        out = []
        for t in range(footprints.shape[1] - 1):
            before, after = footprints[:, t], footprints[:, t + 1]
            motion = after[:, :2] - before[:, :2]
            length = motion.norm(dim=1, keepdim=True)
            along = motion / length.clamp_min(1e-3)  # about zero for a tool that stays put
            across = torch.stack([-along[:, 1], along[:, 0]], dim=1)
            # The heading against the step; a tool that stays put has no step to hold it against.
            turn = before[:, 3:4] - torch.atan2(along[:, 1:2], along[:, :1])
            moving = (length > 1e-3).to(turn.dtype)
            fingers = torch.cat([turn.cos(), turn.sin(), (2 * turn).cos(), (2 * turn).sin()], dim=1) * moving
            offset = position - before[:, :2]
            # In the step's frame: components along and across the tool's motion.
            features = torch.cat([(offset * along).sum(1, keepdim=True) / c.offset_scale,
                                  (offset * across).sum(1, keepdim=True) / c.offset_scale,
                                  length / c.offset_scale, before[:, 2:3], after[:, 2:3],
                                  (last * along).sum(1, keepdim=True) / c.step_scale,
                                  (last * across).sum(1, keepdim=True) / c.step_scale, fingers, shape], dim=1)
            answer = self.step(features)
            step = (answer[:, :1] * along + answer[:, 1:2] * across) * c.step_scale + answer[:, 2:3] * last
            if c.step_bound is not None:
                length = step.norm(dim=1, keepdim=True).clamp_min(1e-6)
                step = step * (c.step_bound * torch.tanh(length / c.step_bound) / length)
            out.append(position + step)
            if truth is None:
                position, last = position + step, step
            else:
                position, last = truth[:, t], truth[:, t] - position
        return torch.stack(out, dim=1)

    def track(self, frame: Tensor, starts: Tensor, footprints: Tensor) -> Tensor:
        """(N, T, M, 2): where each of M objects at ``starts`` (M, 2) in ``frame`` (C, H, W) is
        after each step of N commanded paths ``footprints`` (N, T + 1, 4); the M glimpses are
        taken once and shared by every path."""
        n, m = footprints.shape[0], starts.shape[0]
        glimpses = object_glimpse(frame[None].float().expand(m, -1, -1, -1), starts, self.config.glimpse)
        out = self(starts.repeat(n, 1), footprints.float().repeat_interleave(m, dim=0), glimpses)
        return out.view(n, m, -1, 2).transpose(1, 2)
