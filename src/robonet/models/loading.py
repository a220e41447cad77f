"""Models of every kind, built from a config or from saved weights (a training checkpoint's
model part).

A checkpoint holds ``model_kind`` ("video", "inverse" or "object"; absent in the first ones, which
are all video predictors), ``model_config`` (the config's fields) and ``model`` (the state
dict); training adds its own state beside them, which loading ignores. An ensemble's file
(``model_kind`` "ensemble") holds ``members``, a list of such checkpoints' model parts; a
hybrid's (``model_kind`` "hybrid", :mod:`robonet.models.hybrid`) a ``video`` model's part, its
``objects`` (an object model's part or an ensemble's) and the objects' ``radius``.
"""

from __future__ import annotations

import os
import pickle
import re
from dataclasses import fields
from typing import Any

import torch
from torch import nn

from robonet.models.configs import (
    CONFIG_CLASSES,
    LEGACY_DEFAULTS,
    ModelConfig,
    get_config,
    kind_of_config,
)
from robonet.models.ensemble import ModelEnsemble
from robonet.models.exceptions import ModelError
from robonet.models.hybrid import HybridVideoPredictor
from robonet.models.inputs import TOOL_CHANNELS
from robonet.models.inverse import InverseModel
from robonet.models.object_motion import ObjectMotionModel
from robonet.models.predictor import VideoPredictor

# Kind -> model class (its config class: ``CONFIG_CLASSES``).
MODELS: dict[str, type[nn.Module]] = {"video": VideoPredictor, "inverse": InverseModel, "object": ObjectMotionModel}
ENSEMBLE = "ensemble"  # a file of several models' parts (ModelEnsemble), of no config of its own
HYBRID = "hybrid"  # a video model's part and object models' (HybridVideoPredictor)


def build(config: str | ModelConfig) -> nn.Module:
    """A freshly initialised model, of whichever kind, for a config or a registered config's name."""
    config = get_config(config) if isinstance(config, str) else config
    return MODELS[kind_of_config(config)](config)


def kind_of(model: nn.Module) -> str:
    if isinstance(model, ModelEnsemble):
        return ENSEMBLE
    if isinstance(model, HybridVideoPredictor):
        return HYBRID
    for kind, cls in MODELS.items():
        if isinstance(model, cls):
            return kind
    raise TypeError(f"no checkpoint kind for {type(model).__name__}")


def kind(state: dict[str, Any]) -> str:
    """"video", "inverse", "object" or "ensemble": which model the checkpoint holds."""
    return state.get("model_kind", "video")


def member_states(state: dict[str, Any], source: str = "the checkpoint") -> list[dict[str, Any]]:
    """The model parts a checkpoint holds: an ensemble's members, else the checkpoint itself."""
    if kind(state) != ENSEMBLE:
        return [state]
    members = state.get("members")
    if not isinstance(members, list) or not members or not all(isinstance(m, dict) for m in members):
        raise ModelError(f"{source}: an ensemble's file without its models")
    if any(kind(m) == ENSEMBLE for m in members):
        raise ModelError(f"{source}: an ensemble inside an ensemble; name the models themselves")
    return members


def object_states(state: dict[str, Any], source: str = "the checkpoint") -> list[dict[str, Any]]:
    """The object models' parts a checkpoint holds: its own, an ensemble's or a hybrid's."""
    if kind(state) == HYBRID:
        objects = state.get("objects")
        return object_states(objects, f"{source} (objects)") if isinstance(objects, dict) else []
    return [m for m in member_states(state, source) if kind(m) == "object"]


def model_config(state: dict[str, Any], source: str = "the checkpoint") -> ModelConfig:
    """The config a checkpoint was saved with; :class:`ModelError` (naming ``source``) for
    settings this version does not know, as a newer version's checkpoint may hold."""
    if kind(state) == ENSEMBLE:
        raise ModelError(f"{source}: an ensemble of {len(member_states(state, source))} models, where one model "
                         "is needed")
    if kind(state) == HYBRID:
        raise ModelError(f"{source}: a hybrid of a video model and object models, where one model is needed")
    if kind(state) not in CONFIG_CLASSES:
        raise ModelError(f"{source}: a model of unknown kind {kind(state)!r}; it was saved by another version "
                         "of robonet")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in dict(state["model_config"]).items()}
    if kind(state) == "video":
        values = {**LEGACY_DEFAULTS, **values}
    config_class = CONFIG_CLASSES[kind(state)]
    unknown = sorted(set(values) - {f.name for f in fields(config_class)})
    if unknown:
        raise ModelError(f"{source}: {kind(state)} model settings this version does not know "
                         f"({', '.join(unknown)}); it was saved by another version of robonet")
    return config_class(**values)


def read_state(path: str | os.PathLike) -> dict[str, Any]:
    """A checkpoint's contents, on the CPU; :class:`ModelError` names a missing or unreadable file.

    Only tensors and plain data are read: a checkpoint is shared like data, and unpickling any
    other object would run the code its file names."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ModelError(f"{path}: no such checkpoint") from None
    except pickle.UnpicklingError as exc:
        found = re.search(r"Unsupported global: GLOBAL (\S+)", str(exc))
        if found is None:  # not a pickle torch can read at all
            why = re.search(r"WeightsUnpickler error:\s*(.+?)\s*Check the documentation", str(exc), re.DOTALL)
            raise ModelError(f"{path}: not a readable checkpoint ({(why.group(1) if why else str(exc))[:200]})") \
                from None
        raise ModelError(f"{path}: holds objects other than tensors and plain data ({found.group(1)}); refused, "
                         "since loading them would run code from the file") from None
    except Exception as exc:  # torch raises several unrelated types for a corrupt file
        raise ModelError(f"{path}: not a readable checkpoint ({exc})") from None


def from_state(state: dict[str, Any], source: str = "the checkpoint") -> nn.Module:
    """The checkpoint's model with its weights, in eval mode; :class:`ModelError` (naming
    ``source``) where the weights do not fit the model this version builds from its config. An
    ensemble's file gives a :class:`~robonet.models.ensemble.ModelEnsemble` of its members."""
    if kind(state) == ENSEMBLE:
        return ModelEnsemble([from_state(m, f"{source} (model {i})")
                              for i, m in enumerate(member_states(state, source))]).eval()
    if kind(state) == HYBRID:
        parts = {k: state.get(k) for k in ("video", "objects")}
        if not all(isinstance(v, dict) for v in parts.values()) or not isinstance(state.get("radius"), int | float):
            raise ModelError(f"{source}: a hybrid's file without its video model, object models or radius")
        if kind(parts["video"]) != "video" or kind(parts["objects"]) not in ("object", ENSEMBLE):
            raise ModelError(f"{source}: a hybrid's parts must be a video model and object models")
        return HybridVideoPredictor(from_state(parts["video"], f"{source} (video)"),
                                    from_state(parts["objects"], f"{source} (objects)"), state["radius"]).eval()
    config = model_config(state, source)
    model = MODELS[kind(state)](config)
    try:
        model.load_state_dict(state["model"])
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[-1].strip()
        raise ModelError(f"{source}: its weights do not fit this version's {kind(state)} model ({first}); "
                         "it was saved by another version of robonet: train it again") from None
    return model.eval()


def load_model(path: str | os.PathLike) -> tuple[nn.Module, dict[str, Any]]:
    """The model of a checkpoint with its weights, in eval mode, and the checkpoint itself."""
    state = read_state(path)
    return from_state(state, str(path)), state


def with_map_heads(model: VideoPredictor, gate: bool = False) -> VideoPredictor:
    """``model`` with maps' own masks added (and, with ``gate``, their contact gate), for
    fine-tuning a model trained without them on pixel tracks. Both heads start where they
    change nothing of the frames and little of the maps: the masks' correction at zero (they
    leave out the generated image), the gate open."""
    wanted = {"map_masks": True, "map_gate": gate or model.config.map_gate}
    if all(getattr(model.config, k) == v for k, v in wanted.items()):
        return model
    upgraded = VideoPredictor(model.config.replace(**wanted))
    missing, unexpected = upgraded.load_state_dict(model.state_dict(), strict=False)
    if unexpected or not all(k.startswith(("map_mask_head.", "map_gate.")) for k in missing):
        raise ModelError(f"cannot add the maps' heads: missing {missing}, unexpected {unexpected}")
    return upgraded.train(model.training)


def with_state(model: VideoPredictor, state_dim: int) -> VideoPredictor:
    """``model``, trained without the robot's state, now conditioned on it too: the state's
    channels join the action's in every encoder input with zero weights, and the state
    head starts at no change, so the frames and maps are the old model's until training
    gives the state a use."""
    if model.config.use_state:
        return model
    upgraded = VideoPredictor(model.config.replace(use_state=True, state_dim=state_dim))
    old = model.state_dict()
    weights = {}
    for name, value in upgraded.state_dict().items():
        if name.startswith("state_head."):
            weights[name] = torch.zeros_like(value)
        elif name.startswith("enc_convs.") and name.endswith(".weight"):
            # The tiled condition comes last in each encoder input (VideoPredictor._trunk).
            weights[name] = torch.cat([old[name], value.new_zeros(value.shape[0], state_dim, *value.shape[2:])],
                                      dim=1)
        else:
            weights[name] = old[name]
    upgraded.load_state_dict(weights)
    return upgraded.train(model.training)


def with_tool_points(model: VideoPredictor) -> VideoPredictor:
    """``model``, trained without them, now reading the commanded tool's footprints: their
    images join the frame in the first encoder input with zero weights, so the frames and
    maps are the old model's until training gives them a use."""
    if model.config.tool_points:
        return model
    upgraded = VideoPredictor(model.config.replace(tool_points=True))
    weights = model.state_dict()
    first = weights["enc_convs.0.weight"]
    image = model.config.image_channels  # the frame comes first in the encoder's input (VideoPredictor._trunk)
    extra = first.new_zeros(first.shape[0], TOOL_CHANNELS, *first.shape[2:])
    weights["enc_convs.0.weight"] = torch.cat([first[:, :image], extra, first[:, image:]], dim=1)
    upgraded.load_state_dict(weights)
    return upgraded.train(model.training)
