"""What the training loop needs to know about one kind of model, behind one small contract.

The loop (optimiser, schedules, precision, sampling, distributed set-up, checkpoints,
logging) is shared; a :class:`Task` builds its model, turns a batch into a loss, and
validates. The loop picks the task by the kind of ``cfg.model``'s config
(:data:`robonet.train.loop.TASKS`): :class:`~robonet.train.inverse_task.InverseTask` or the
video predictor's :class:`~robonet.train.video_task.VideoTask`; a fine-tuning run takes its
checkpoint's kind.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn

from robonet.data.dataset import RoboNetDataset
from robonet.models import precision
from robonet.train.config import TrainConfig


@dataclass(frozen=True)
class Start:
    """A fine-tune's starting point: its checkpoint's path (for messages) and model, read once."""

    path: str
    model: nn.Module


class Task(ABC):
    """One kind of model trained by :func:`robonet.train.loop.train`; ``default_lr`` is the
    peak learning rate of a run that names none."""

    default_lr = 1e-3

    def __init__(self, cfg: TrainConfig):
        self.cfg = cfg

    @abstractmethod
    def build(self, start: Start | None, train_set: RoboNetDataset) -> nn.Module:
        """A fresh model for the run (or the fine-tune's ``start``), in train mode."""

    @abstractmethod
    def loss(self, net: nn.Module, batch: dict, device: torch.device, draw: int,
             schedule_step: float) -> tuple[Tensor, dict]:
        """The batch's loss and the scalars to log beside it (shown on the progress bar).

        ``draw`` numbers the batch in the run (step and rank): random choices of the task are
        seeded by it, not drawn from the global stream, which the data loader also draws from
        whenever it starts, so a resumed run makes the uninterrupted run's choices.
        ``schedule_step`` is where a step-dependent schedule stands (a budgeted run's is
        stretched over the budget)."""

    @abstractmethod
    def validate(self, model: nn.Module, dataset: RoboNetDataset, device: torch.device,
                 batches: int) -> dict[str, float]:
        """Metrics on fixed validation samples, each beside its trivial baseline's."""

    @abstractmethod
    def describe(self, metrics: dict[str, float]) -> str:
        """One line of :meth:`validate`'s metrics for the console."""

    def param_groups(self, model: nn.Module) -> list[dict]:
        """The optimiser's parameter groups, each with its peak ``lr`` (annealed alike)."""
        return [{"params": list(model.parameters()), "lr": self.cfg.lr}]

    def precision(self, device_type: str) -> str:
        """The run log's line on the arithmetic this task trains in."""
        return precision.describe(self.cfg.precision, device_type)

    def visualise(self, model: nn.Module, dataset: RoboNetDataset, device: torch.device) -> np.ndarray | None:
        """A (T, H, W, 3) uint8 video of the model at work, or None where there is none."""
        return None
