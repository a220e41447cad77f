"""Colour augmentation of whole clips: one brightness/contrast/saturation draw per clip."""

from __future__ import annotations

import numpy as np


def color_jitter(images: np.ndarray, strength: float, rng: np.random.Generator) -> np.ndarray:
    """Jitter uint8 images (..., H, W, 3) by factors in [1 - strength, 1 + strength].

    The same factors apply to every frame and camera of a clip, so motion stays the only
    thing that changes over time.
    """
    if strength <= 0:
        return images
    brightness, contrast, saturation = rng.uniform(1 - strength, 1 + strength, 3)
    x = images.astype(np.float32) * brightness
    mean = x.mean(axis=(-3, -2, -1), keepdims=True)
    x = (x - mean) * contrast + mean
    gray = x.mean(axis=-1, keepdims=True)
    x = (x - gray) * saturation + gray
    return np.clip(x, 0, 255).astype(np.uint8)
