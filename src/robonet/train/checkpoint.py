"""Checkpoints that carry their configs: model, optimiser, schedule and step, written atomically."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Protocol

import torch

from robonet.atomic import atomic_path
from robonet.models.loading import MODELS, kind, kind_of, load_model, model_config, read_state
from robonet.train.config import TrainConfig

__all__ = ["LAST", "MODELS", "kind", "load", "load_model", "model_config", "save"]

LAST = "last.pt"  # a run folder's latest checkpoint, the one a stopped run resumes from


class RunConfig(Protocol):
    """A training run's settings as a checkpoint keeps them (:class:`TrainConfig`, or the
    object model's :class:`~robonet.train.object_motion.ObjectTrainConfig`)."""

    def to_dict(self) -> dict: ...


def save(path: str | os.PathLike, model: torch.nn.Module, train_config: TrainConfig | RunConfig, step: int,
         optimizer: torch.optim.Optimizer | None = None, scheduler: Any = None, extra: dict | None = None) -> Path:
    path = Path(path)
    state = {
        "model": model.state_dict(),
        "model_kind": kind_of(model),
        "model_config": dataclasses.asdict(model.config),
        "train_config": train_config.to_dict(),
        "step": step,
        "optimizer": None if optimizer is None else optimizer.state_dict(),
        "scheduler": None if scheduler is None else scheduler.state_dict(),
        "extra": extra or {},
    }
    with atomic_path(path) as tmp:
        torch.save(state, tmp)
    return path


def load(path: str | os.PathLike) -> dict[str, Any]:
    """The checkpoint's contents; ``load_model`` builds the model from it."""
    return read_state(path)
