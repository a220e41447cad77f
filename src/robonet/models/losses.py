"""Training losses: reconstruction of the predicted frames (any matching shapes), the
distance a transported designated pixel ends from where the world took it, and the
cross-entropy of the maps' contact gates against whether each point moved."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from robonet.models.choices import LOSS_NAMES
from robonet.models.pixel_maps import expected_pixels


def l1_loss(predicted: Tensor, target: Tensor) -> Tensor:
    """Mean absolute error, computed in float32 even under bf16 autocast."""
    return (predicted.float() - target.float()).abs().mean()


def l2_loss(predicted: Tensor, target: Tensor) -> Tensor:
    """Mean squared error, computed in float32 even under bf16 autocast."""
    return (predicted.float() - target.float()).square().mean()


def pyramid_l1(predicted: Tensor, target: Tensor, levels: int = 4) -> Tensor:
    """L1 summed over a Gaussian pyramid of the error (full, 1/2, 1/4, 1/8 by default).

    The coarse levels give a warp that is a few pixels off a gradient towards the right
    displacement, where plain L1 sees only the pixels within one of an edge. The pyramid is
    linear, so it is built on the error, once. ``predicted``/``target`` are (..., C, H, W).
    """
    error = (predicted.float() - target.float()).flatten(0, -4)
    total = error.abs().mean()
    for _ in range(levels - 1):
        if min(error.shape[-2:]) < 4:
            break
        error = _blur(error)[..., ::2, ::2]
        total = total + error.abs().mean()
    return total


def _blur(x: Tensor) -> Tensor:
    """Separable 5-tap binomial blur (sigma about 1 px) of (N, C, H, W), reflected at the edges."""
    c = x.shape[1]
    k = x.new_tensor([1.0, 4.0, 6.0, 4.0, 1.0]) / 16
    x = F.pad(x, (2, 2, 2, 2), mode="reflect")
    x = F.conv2d(x, k.view(1, 1, 1, 5).expand(c, 1, 1, 5), groups=c)
    return F.conv2d(x, k.view(1, 1, 5, 1).expand(c, 1, 5, 1), groups=c)


LOSSES = dict(zip(LOSS_NAMES, (l1_loss, l2_loss, pyramid_l1), strict=True))


def track_loss(maps: Tensor, tracks: Tensor, valid: Tensor, point_weights: Tensor | None = None) -> Tensor:
    """Mean distance (pixels) between transported maps' expected positions and true tracks.

    ``maps`` (B, T, M, H, W) as the predictor transports them; ``tracks`` (B, T, M, 2) true
    (row, col); ``valid`` (B, T, M) marks the points that count (zero when none does);
    ``point_weights``, (M,) or per clip (B, 1, M), weighs the points against each other (the mean is over the
    weights). The distance is smoothed at zero (``sqrt(d^2 + 0.01)``) so a perfect track has
    a gradient.
    """
    error = expected_pixels(maps.float()) - tracks.float()
    distance = (error.square().sum(-1) + 0.01).sqrt()
    weight = valid.float() if point_weights is None else valid.float() * point_weights.to(distance)
    return (distance * weight).sum() / weight.sum().clamp_min(1e-6)


def gate_loss(gates: Tensor, moved: Tensor, valid: Tensor) -> Tensor:
    """Mean binary cross-entropy of ``gates`` (B, T, M), the predicted probability that each
    point moves in each step, against ``moved`` (B, T, M) over the points ``valid`` marks
    (zero when none does). Computed in float32, outside autocast, whose bf16 the plain
    cross-entropy of probabilities refuses."""
    with torch.autocast(gates.device.type, enabled=False):
        bce = F.binary_cross_entropy(gates.float().clamp(1e-6, 1 - 1e-6), moved.float(), reduction="none")
    weight = valid.float()
    return (bce * weight).sum() / weight.sum().clamp_min(1e-6)
