"""Checkpoints that carry their configs: model, optimiser, schedule and step, written atomically."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

from robonet.atomic import atomic_path
from robonet.models.configs import PredictorConfig
from robonet.models.inverse import InverseConfig, InverseModel
from robonet.models.predictor import VideoPredictor
from robonet.train.config import TrainConfig

# Kind -> (model class, its config class). Checkpoints from before the inverse model have no
# "model_kind": they are all video predictors.
MODELS: dict[str, tuple[type[nn.Module], type]] = {
    "video": (VideoPredictor, PredictorConfig),
    "inverse": (InverseModel, InverseConfig),
}


def _kind_of(model: nn.Module) -> str:
    for kind, (cls, _) in MODELS.items():
        if isinstance(model, cls):
            return kind
    raise TypeError(f"no checkpoint kind for {type(model).__name__}")


def save(path: str | os.PathLike, model: torch.nn.Module, train_config: TrainConfig, step: int,
         optimizer: torch.optim.Optimizer | None = None, scheduler: Any = None, extra: dict | None = None) -> Path:
    path = Path(path)
    state = {
        "model": model.state_dict(),
        "model_kind": _kind_of(model),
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
    return torch.load(path, map_location="cpu", weights_only=False)


def kind(state: dict[str, Any]) -> str:
    """"video" or "inverse": which model the checkpoint holds."""
    return state.get("model_kind", "video")


def model_config(state: dict[str, Any]) -> PredictorConfig | InverseConfig:
    values = dict(state["model_config"])
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return MODELS[kind(state)][1](**values)


def load_model(path: str | os.PathLike) -> tuple[VideoPredictor | InverseModel, dict[str, Any]]:
    """The model of a checkpoint with its weights, in eval mode, and the checkpoint itself."""
    state = load(path)
    model = MODELS[kind(state)][0](model_config(state))
    model.load_state_dict(state["model"])
    return model.eval(), state
