"""Video models that ship inside the package, loadable by name: nothing is downloaded.

Each file in ``robonet/models/weights/`` holds a model's kind, config and weights (the
optimiser state of training is dropped) and a ``card``: what it was trained on (robots,
camera, data), the exact command, and what it scored. ``benchmarks/bench_train.py --ship``
writes them.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

import torch

from robonet.atomic import atomic_path
from robonet.models.exceptions import ModelError
from robonet.models.loading import from_state, read_state

WEIGHTS = "weights"
_SUFFIX = ".pt"


def pretrained_names() -> list[str]:
    """Names of the models that ship with this installation."""
    folder = resources.files("robonet.models") / WEIGHTS
    return sorted(p.name[: -len(_SUFFIX)] for p in folder.iterdir() if p.name.endswith(_SUFFIX))


def pretrained_path(name: str) -> Path:
    """The file of the shipped model ``name``; :class:`ModelError` lists the known names."""
    names = pretrained_names()
    if name not in names:
        raise ModelError(f"no pretrained model {name!r} (shipped: {', '.join(names) or 'none'})")
    return Path(str(resources.files("robonet.models") / WEIGHTS / f"{name}{_SUFFIX}"))


def pretrained(name: str) -> torch.nn.Module:
    """The shipped model ``name`` with its weights, in eval mode, e.g. ``pretrained("push-base")``."""
    return from_state(read_state(pretrained_path(name)))


def card(name: str) -> dict[str, Any]:
    """What the shipped model ``name`` was trained on, how, and what it scored."""
    return dict(read_state(pretrained_path(name)).get("card", {}))


def write_pretrained(checkpoint: str | os.PathLike, dest: str | os.PathLike, info: dict[str, Any]) -> Path:
    """Write a training ``checkpoint``'s model (kind, config, weights) with the card ``info`` to
    ``dest``, atomically; the optimiser state stays behind."""
    state = read_state(checkpoint)
    slim = {k: state[k] for k in ("model_kind", "model_config", "model") if k in state}
    slim["card"] = {**info, "train_config": state.get("train_config"), "step": state.get("step")}
    dest = Path(dest)
    with atomic_path(dest) as tmp:
        torch.save(slim, tmp)
    return dest
