"""Numeric precision on the CPU: bf16 autocast plus channels_last, chosen per machine.

On CPUs with native bf16 (AVX-512 BF16 or AMX) convolutions in channels_last run 2-3 times
faster under bf16 autocast; on a CPU without it (seen: a Xeon with AVX-512F only) a bf16
matmul ran at half the fp32 speed. ``"auto"`` therefore picks bf16 only where the hardware
has it. Flow fields, warping, compositing and the losses stay float32 inside the model, so
the autocast context is the only switch callers need.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator

import torch
from torch import nn

from robonet.models.choices import PRECISIONS

_BF16_FLAGS = ("amx_bf16", "avx512_bf16")


def to_channels_last(module: nn.Module) -> nn.Module:
    """Store ``module``'s convolution weights channels_last (in place); returns it."""
    return module.to(memory_format=torch.channels_last)


@functools.cache
def cpu_bf16_flags() -> tuple[str, ...]:
    """The CPU's native-bf16 flags from /proc/cpuinfo (empty where it has none or no such file)."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line.split(":", 1)[1].split() for line in f if line.startswith("flags")), [])
    except OSError:
        return ()
    return tuple(flag for flag in _BF16_FLAGS if flag in flags)


def resolve(precision: str, device_type: str = "cpu") -> str:
    """``precision`` itself, or for ``"auto"`` the one this machine runs faster."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if precision != "auto":
        return precision
    if device_type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    return "bf16" if cpu_bf16_flags() else "fp32"


def describe(precision: str, device_type: str = "cpu") -> str:
    """One line for a run's log: what was chosen and why."""
    chosen = resolve(precision, device_type)
    if precision != "auto":
        return f"precision {chosen} (as asked)"
    if device_type == "cuda":
        return f"precision {chosen} (auto: the GPU {'supports' if chosen == 'bf16' else 'lacks'} bf16)"
    why = f"the CPU has {', '.join(cpu_bf16_flags())}" if chosen == "bf16" else "the CPU has no native bf16"
    return f"precision {chosen} (auto: {why})"


@contextlib.contextmanager
def autocast(precision: str = "auto", device_type: str = "cpu") -> Iterator[None]:
    """Run the enclosed forward pass in ``precision`` ("auto", "fp32" or "bf16")."""
    if resolve(precision, device_type) == "fp32":
        yield
        return
    with torch.autocast(device_type, dtype=torch.bfloat16):
        yield
