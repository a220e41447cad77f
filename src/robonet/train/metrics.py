"""Image quality per predicted step: PSNR and SSIM (images in [0, 1])."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def psnr(predicted: Tensor, target: Tensor) -> Tensor:
    """PSNR in dB per sample and step: inputs (B, T, C, H, W), output (B, T)."""
    mse = (predicted - target).pow(2).mean(dim=(2, 3, 4)).clamp_min(1e-10)
    return 10 * torch.log10(1.0 / mse)


def _gaussian(size: int = 7, sigma: float = 1.5) -> Tensor:
    x = torch.arange(size, dtype=torch.float32) - size // 2
    g = torch.exp(-(x**2) / (2 * sigma**2))
    return g / g.sum()


def ssim(predicted: Tensor, target: Tensor, window: int = 7) -> Tensor:
    """Mean SSIM per sample and step (Gaussian window, per channel): (B, T, C, H, W) -> (B, T)."""
    b, t, c, h, w = predicted.shape
    x = predicted.reshape(b * t, c, h, w).float()
    y = target.reshape(b * t, c, h, w).float()
    g = _gaussian(window)
    kernel = (g[:, None] * g[None, :]).expand(c, 1, window, window).contiguous()

    def blur(z: Tensor) -> Tensor:
        return F.conv2d(z, kernel, groups=c)

    c1, c2 = 0.01**2, 0.03**2
    mx, my = blur(x), blur(y)
    sxx, syy, sxy = blur(x * x) - mx**2, blur(y * y) - my**2, blur(x * y) - mx * my
    value = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx**2 + my**2 + c1) * (sxx + syy + c2))
    return value.mean(dim=(1, 2, 3)).reshape(b, t)
