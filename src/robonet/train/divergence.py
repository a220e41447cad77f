"""One check every training loop makes on each step's loss: a non-finite loss stops the run
before it reaches the optimiser, so no checkpoint of NaN weights overwrites the last good one."""

from __future__ import annotations

import math

from torch import Tensor

from robonet.errors import RoboNetError


def finite_loss(loss: Tensor, step: int) -> float:
    """``loss`` as a float, or a one-line error naming the step where training diverged."""
    value = loss.item()
    if not math.isfinite(value):
        raise RoboNetError(f"training diverged at step {step}: loss {value}; the last checkpoint is the last "
                           "finite one (try a lower --lr)")
    return value
