"""Training: the loop, configs, checkpoints, evaluation, distributed set-up.

``train`` is imported on first use (it needs torch); ``TrainConfig`` does not.
"""

from __future__ import annotations

from robonet.train.config import TrainConfig

__all__ = ["TrainConfig", "train"]


def __getattr__(name: str) -> object:
    if name == "train":
        from robonet.train.loop import train

        return train
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
