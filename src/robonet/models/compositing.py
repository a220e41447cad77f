"""Mask compositing: the predicted frame as a per-pixel convex mix of candidate images."""

from __future__ import annotations

import torch
from torch import Tensor

from robonet.models.warping import flow_to_grid, sample


def composite(candidates: Tensor, masks: Tensor) -> Tensor:
    """Mix ``candidates`` (B, S, C, H, W) with ``masks`` (B, S, H, W) that sum to one over S.

    The same masks composite the frame and any maps transported alongside it.
    """
    return (candidates * masks.unsqueeze(2)).sum(dim=1)


def object_masks(now: Tensor, after: Tensor, size: tuple[int, int], radius: float) -> Tensor:
    """(B, K, H, W) masks of what each object's step sweeps: every pixel within ``radius`` of
    the segment from ``now`` to ``after`` ((B, K, 2) row and column pixels) is one, a pixel
    beyond zero, linear between (an edge at sub-pixel positions). The swept part behind the
    object is in it, so the mass a map left there goes with the object instead of staying."""
    h, w = size
    rows = torch.arange(h, device=now.device, dtype=torch.float32).view(1, 1, h, 1)
    cols = torch.arange(w, device=now.device, dtype=torch.float32).view(1, 1, 1, w)
    a, step = now.float()[..., None, None, :], (after - now).float()[..., None, None, :]
    p = torch.stack(torch.broadcast_tensors(rows, cols), dim=-1)  # (1, 1, H, W, 2)
    along = (((p - a) * step).sum(-1) / (step * step).sum(-1).clamp_min(1e-12)).clamp(0.0, 1.0)
    distance = (p - a - along[..., None] * step).norm(dim=-1)
    return (radius + 0.5 - distance).clamp(0.0, 1.0)


def object_sources(now: Tensor, after: Tensor, size: tuple[int, int], radius: float) -> tuple[Tensor, Tensor]:
    """One step's object sources: the sampling grids (B, K, H, W, 2) that translate an image by
    each object's step, from ``now`` to ``after`` ((B, K, 2) row and column pixels), and the
    masks of what the steps sweep (:func:`object_masks`). Built once, they move the frame and
    the maps alike (:func:`composite_objects`)."""
    h, w = size
    # Backward warping samples the previous image at p - step (warping.py: flow is x, y).
    flows = -(after - now).flip(-1).float()
    b, k = flows.shape[:2]
    grids = flow_to_grid(flows.reshape(b * k, 2, 1, 1).expand(-1, -1, h, w)).view(b, k, h, w, 2)
    return grids, object_masks(now, after, size, radius)


def composite_objects(previous: Tensor, predicted: Tensor, sources: tuple[Tensor, Tensor], padding_mode: str,
                      own_maps: bool = False) -> Tensor:
    """``predicted`` (B, C, H, W) with one more source per object mixed over it: ``previous``
    (B, C, H, W) translated by the object's step over what the step sweeps (``sources``, from
    :func:`object_sources`).

    Frames and designated-pixel maps go through the same sources. With ``own_maps`` the first K
    channels are the K objects' own maps, which move by their object's source alone: a video
    model whose warps drag part of an object's pixel away with the arm (rounds 1-19) would
    otherwise leave that part beyond the sweep, pulling the map's expected pixel off the object."""
    grids, masks = sources
    masks = masks.to(predicted.dtype)
    for k in range(grids.shape[1]):
        moved = sample(previous, grids[:, k], padding_mode)
        mask = masks[:, k : k + 1]
        if own_maps:
            mask = mask.repeat(1, predicted.shape[1], 1, 1)
            mask[:, k] = 1.0
        predicted = torch.lerp(predicted, moved.to(predicted.dtype), mask)
    return predicted
