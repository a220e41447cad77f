"""Numeric precision on the CPU: bf16 autocast plus channels_last (DESIGN.md section 7).

On CPUs with native bf16 (AVX-512 BF16 or AMX) convolutions in channels_last run several
times faster under bf16 autocast. Flow fields, warping, compositing and the losses stay
float32 inside the model, so the autocast context is the only switch callers need.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch
from torch import nn

PRECISIONS = ("fp32", "bf16")


def to_channels_last(module: nn.Module) -> nn.Module:
    """Store ``module``'s convolution weights channels_last (in place); returns it."""
    return module.to(memory_format=torch.channels_last)


@contextlib.contextmanager
def autocast(precision: str = "bf16", device_type: str = "cpu") -> Iterator[None]:
    """Run the enclosed forward pass in ``precision`` ("fp32" or "bf16")."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if precision == "fp32":
        yield
        return
    with torch.autocast(device_type, dtype=torch.bfloat16):
        yield
