"""Correlated (low-pass filtered) Gaussian action noise for sampling planners."""

from __future__ import annotations

import numpy as np

from robonet.errors import ConfigError


def correlated_noise(rng: np.random.Generator, samples: int, horizon: int, dims: int, beta: float) -> np.ndarray:
    """(samples, horizon, dims) unit-variance noise whose steps correlate as ``beta ** lag``.

    A first-order low-pass filter (AR(1)): ``e_t = beta e_{t-1} + sqrt(1 - beta^2) w_t``,
    started from its stationary distribution, so every step has variance one and smooth
    sequences are as likely at the start of the horizon as at its end. ``beta = 0`` gives
    white noise.
    """
    if not 0.0 <= beta < 1.0:
        raise ConfigError(f"beta must be in [0, 1), got {beta}")
    white = rng.standard_normal((samples, horizon, dims))
    out = np.empty_like(white)
    out[:, 0] = white[:, 0]
    scale = np.sqrt(1.0 - beta**2)
    for t in range(1, horizon):
        out[:, t] = beta * out[:, t - 1] + scale * white[:, t]
    return out
