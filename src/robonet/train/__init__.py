"""Training: the loop, configs, checkpoints, evaluation, distributed set-up."""

from robonet.train.config import TrainConfig
from robonet.train.loop import train

__all__ = ["TrainConfig", "train"]
