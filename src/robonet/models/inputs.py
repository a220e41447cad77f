"""A rollout's inputs, checked and shaped: tensors shared by many sequences or given per
sequence, the rows that take the ground truth under scheduled sampling, the action's units,
vectors tiled over feature maps. Every check raises a :class:`ModelError` that says what
shape was expected."""

from __future__ import annotations

import torch
from torch import Tensor

from robonet.models.configs import PredictorConfig
from robonet.models.exceptions import ModelError


def context_maps(pixel_maps: Tensor, n: int, size: tuple[int, int]) -> Tensor:
    """(B, n, M, H, W) float maps at each of the ``n`` context frames, from maps given at the
    last one (B, M, H, W) or at each."""
    if pixel_maps.dim() == 4:
        # Known at the last context frame only: the earlier ones carry none of the
        # mass (copying it there would claim the pixel stood still in the context).
        earlier = pixel_maps.new_zeros(pixel_maps.shape[0], n - 1, *pixel_maps.shape[1:])
        pixel_maps = torch.cat([earlier, pixel_maps.unsqueeze(1)], dim=1)
    _check(pixel_maps.dim() == 5 and pixel_maps.shape[1] == n and pixel_maps.shape[-2:] == size,
           f"pixel_maps must be (N, M, H, W) or (N, {n}, M, H, W) at the frames' size, got {tuple(pixel_maps.shape)}")
    return pixel_maps.float()


TOOL_CHANNELS = 2  # the footprint's blob, and the blob times its lowness
TOOL_SIGMA_PX = 1.5


def tool_images(points: Tensor, size: tuple[int, int], dtype: torch.dtype) -> Tensor:
    """(B, 2, H, W) images of footprints ``points`` (B, 3) as (row, col, lowness): a Gaussian
    blob of :data:`TOOL_SIGMA_PX` at (row, col), then the same blob times the lowness."""
    h, w = size
    rows = torch.arange(h, device=points.device, dtype=torch.float32).view(1, h, 1)
    cols = torch.arange(w, device=points.device, dtype=torch.float32).view(1, 1, w)
    p = points.float()
    blob = torch.exp(-((rows - p[:, 0, None, None]) ** 2 + (cols - p[:, 1, None, None]) ** 2)
                     / (2 * TOOL_SIGMA_PX**2))
    return torch.stack([blob, blob * p[:, 2, None, None]], dim=1).to(dtype)


def check_tool_points(config: PredictorConfig, points: Tensor | None, batch: int, frames: int) -> None:
    """Footprints (B or 1, >= frames, 3) where the config reads them, None where it does not."""
    if not config.tool_points:
        _check(points is None, "this config does not read tool points; pass tool_points=None")
        return
    _check(points is not None and points.dim() == 3 and points.shape[0] in (1, batch)
           and points.shape[1] >= frames and points.shape[2] == 3,
           f"this config needs tool_points (B, {frames}, 3): the commanded tool's footprint at every frame")


def tile(vector: Tensor, like: Tensor) -> Tensor:
    """Broadcast ``vector`` (B, D) over the spatial size of ``like`` (B, C, H, W)."""
    b, _, h, w = like.shape
    return vector.to(like.dtype)[:, :, None, None].expand(b, -1, h, w)


def shared_rows(tensor: Tensor, rows: slice, batch: int) -> Tensor:
    """The ``rows`` of a per-sequence ``tensor`` of ``batch`` rows, or a shared batch of one
    expanded to as many rows (a view, not a copy)."""
    if tensor.shape[0] == batch:
        return tensor[rows]
    _check(tensor.shape[0] == 1, f"batch of {tensor.shape[0]} cannot be shared by {batch}")
    return tensor.expand(len(range(batch)[rows]), *tensor.shape[1:])


def materialise(tensor: Tensor, rows: slice, batch: int) -> Tensor:
    """:func:`shared_rows` copied into its own memory, keeping channels_last if it was."""
    layout = (
        torch.channels_last if tensor.is_contiguous(memory_format=torch.channels_last)
        else torch.contiguous_format
    )
    return shared_rows(tensor, rows, batch).contiguous(memory_format=layout)


def choose_rows(batch: int, prob: float, device: torch.device) -> Tensor:
    """Exactly ``round(batch * prob)`` samples, chosen at random, take the ground truth."""
    chosen = torch.zeros(batch, dtype=torch.bool, device=device)
    chosen[torch.randperm(batch, device=device)[: round(batch * prob)]] = True
    return chosen

def check_predict_inputs(config: PredictorConfig, context_frames: Tensor, context_actions: Tensor,
                         future_actions: Tensor, context_states: Tensor | None) -> None:
    """The shapes :meth:`VideoPredictor.predict` needs."""
    n = config.context_frames
    _check(future_actions.dim() == 3 and future_actions.shape[-1] == config.action_dim,
           f"future_actions must be (N, T, {config.action_dim}), got {tuple(future_actions.shape)}")
    _check(context_frames.dim() == 5 and context_frames.shape[1] == n,
           f"context_frames must be (N, {n}, C, H, W), got {tuple(context_frames.shape)}")
    _check(context_actions.dim() == 3 and context_actions.shape[1] == n - 1,
           f"context_actions must be (N, {n - 1}, A), got {tuple(context_actions.shape)}")
    check_states(config, context_states, context_frames.shape[0], n)


def check_clip(config: PredictorConfig, frames: Tensor, actions: Tensor, states: Tensor | None) -> int:
    """The shapes :meth:`VideoPredictor.forward` needs; returns the clip's length."""
    n = config.context_frames
    _check(frames.dim() == 5, f"frames must be (B, T, C, H, W), got {tuple(frames.shape)}")
    t = frames.shape[1]
    _check(t > n, f"a clip needs more than {n} frames, got {t}")
    _check(actions.dim() == 3 and actions.shape[1] >= t - 1,
           f"actions must be (B, {t - 1}, A) for {t} frames, got {tuple(actions.shape)}")
    check_states(config, states, frames.shape[0], t)
    return t


def check_states(config: PredictorConfig, states: Tensor | None, batch: int, frames: int) -> None:
    """States (B, >= frames, S) where the config uses them, None where it does not."""
    if not config.use_state:
        _check(states is None, "this config does not use states; pass states=None")
        return
    _check(
        states is not None and states.dim() == 3 and states.shape[0] == batch
        and states.shape[1] >= frames and states.shape[2] == config.state_dim,
        f"this config needs states (B, {frames}, {config.state_dim})",
    )


def action_unit(config: PredictorConfig) -> Tensor:
    """Per-dimension divisor of the actions: ``action_scale``, then ones."""
    unit = torch.ones(config.action_dim)
    scale = config.action_scale[: config.action_dim]
    unit[: len(scale)] = torch.tensor(scale)
    return unit


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ModelError(message)
