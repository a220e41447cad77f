"""CDNA transforms: per-sample normalised convolution kernels applied to an image.

Each sample gets K kernels of size k x k, predicted by the network; each kernel is
non-negative and sums to one, so it moves content (a one-hot map stays a distribution
away from the borders) instead of changing its brightness.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor

# Kernels are shifted ReLUs rather than a softmax so that exactly zero weights are possible.
_RELU_SHIFT = 1e-12


def normalize_kernels(raw: Tensor) -> Tensor:
    """Turn raw network outputs (B, K, k, k) into non-negative kernels that sum to one."""
    kernels = F.relu(raw - _RELU_SHIFT) + _RELU_SHIFT
    return kernels / kernels.sum(dim=(-2, -1), keepdim=True)


def apply_cdna(images: Tensor, kernels: Tensor) -> Tensor:
    """Convolve each sample's ``images`` (B, C, H, W) with its ``kernels`` (B, K, k, k).

    Returns (B, K, C, H, W). Works for any C; zero padding, so mass can leave the frame.
    """
    b, c, h, w = images.shape
    k = kernels.shape[1]
    size = kernels.shape[-1]
    # Channels become the batch and samples the groups: one grouped conv for the whole batch.
    out = F.conv2d(
        images.transpose(0, 1).reshape(c, b, h, w),
        kernels.reshape(b * k, 1, size, size).to(images.dtype),
        padding=size // 2, groups=b,
    )
    return out.reshape(c, b, k, h, w).permute(1, 2, 0, 3, 4)
