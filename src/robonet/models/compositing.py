"""Mask compositing: the predicted frame as a per-pixel convex mix of candidate images."""

from __future__ import annotations

from torch import Tensor


def composite(candidates: Tensor, masks: Tensor) -> Tensor:
    """Mix ``candidates`` (B, S, C, H, W) with ``masks`` (B, S, H, W) that sum to one over S.

    The same masks composite the frame and any maps transported alongside it.
    """
    return (candidates * masks.unsqueeze(2)).sum(dim=1)
