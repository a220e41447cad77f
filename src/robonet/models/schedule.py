"""Scheduled sampling: how often training feeds the ground truth instead of predictions."""

from __future__ import annotations

import math


def inverse_sigmoid(step: int, k: float = 900.0) -> float:
    """Probability of feeding the ground truth at training ``step``: ``k / (k + exp(step / k))``.

    Starts near 1 (teacher forcing) and falls to 0 (closed loop); the drop is centred at
    ``step = k * ln(k)`` (about 6,100 steps for the SAVP default ``k = 900``).
    """
    if k < 1.0:
        raise ValueError(f"k must be at least 1, got {k}")
    exponent = step / k
    # exp overflows past ~709; by then the probability is 0 to double precision anyway.
    return 0.0 if exponent > 700.0 else k / (k + math.exp(exponent))
