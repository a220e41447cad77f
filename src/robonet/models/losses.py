"""Reconstruction losses between predicted and true frames (any matching shapes)."""

from __future__ import annotations

from torch import Tensor


def l1_loss(predicted: Tensor, target: Tensor) -> Tensor:
    """Mean absolute error, computed in float32 even under bf16 autocast."""
    return (predicted.float() - target.float()).abs().mean()


def l2_loss(predicted: Tensor, target: Tensor) -> Tensor:
    """Mean squared error, computed in float32 even under bf16 autocast."""
    return (predicted.float() - target.float()).square().mean()
