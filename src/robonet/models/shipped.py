"""Models that ship inside the package, loadable by name: nothing is downloaded.

Each file in ``robonet/models/weights/`` holds a model's kind, config and weights (the
optimiser state of training is dropped) and a ``card``: what it was trained on (robots,
camera, data), the exact command, and what it scored. ``benchmarks/bench_train.py --ship``
and ``benchmarks/bench_object_seeds.py --ship`` write them; an ensemble's file holds several
models (:func:`write_pretrained`), a hybrid's a video model and object models (:func:`write_hybrid`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import torch

from robonet.atomic import atomic_path
from robonet.models.exceptions import ModelError
from robonet.models.loading import ENSEMBLE, HYBRID, from_state, kind, member_states, read_state

WEIGHTS = "weights"
_SUFFIX = ".pt"


def weights_dir() -> Path:
    """The package's folder of shipped models."""
    return Path(str(resources.files("robonet.models") / WEIGHTS))


def pretrained_names() -> list[str]:
    """Names of the models that ship with this installation."""
    return sorted(p.name[: -len(_SUFFIX)] for p in weights_dir().iterdir() if p.name.endswith(_SUFFIX))


def pretrained_path(name: str) -> Path:
    """The file of the shipped model ``name``; :class:`ModelError` lists the known names."""
    names = pretrained_names()
    if name not in names:
        raise ModelError(f"no pretrained model {name!r} (shipped: {', '.join(names) or 'none'})")
    return weights_dir() / f"{name}{_SUFFIX}"


def pretrained(name: str) -> torch.nn.Module:
    """The shipped model ``name`` with its weights, in eval mode, e.g. ``pretrained("push-base")``;
    an ensemble's name gives a :class:`~robonet.models.ensemble.ModelEnsemble`."""
    return from_state(read_state(pretrained_path(name)))


def card(name: str) -> dict[str, Any]:
    """What the shipped model ``name`` was trained on, how, and what it scored."""
    return checkpoint_card(pretrained_path(name))


def checkpoint_card(path: str | os.PathLike) -> dict[str, Any]:
    """The card of any checkpoint file (empty for a training checkpoint, which has none)."""
    return dict(read_state(path).get("card") or {})


def card_camera(info: dict[str, Any]) -> str | None:
    """The named camera a card's model was trained with (None: it saw each task's own)."""
    return (info.get("cameras") or [None])[0]


def write_pretrained(checkpoints: str | os.PathLike | Sequence[str | os.PathLike], dest: str | os.PathLike,
                     info: dict[str, Any]) -> Path:
    """Write a training checkpoint's model (kind, config, weights), or several checkpoints' as one
    ensemble (:class:`~robonet.models.ensemble.ModelEnsemble`; an ensemble's file among them gives
    its models), with the card ``info`` to ``dest``, atomically; the optimiser state stays behind."""
    paths = [checkpoints] if isinstance(checkpoints, str | os.PathLike) else list(checkpoints)
    if not paths:
        raise ModelError("nothing to ship: no checkpoint named")
    models, runs = [], []
    for path in paths:
        state = read_state(path)
        if kind(state) == HYBRID:
            raise ModelError(f"{path}: a hybrid; an ensemble holds video or object models (a hybrid's objects may "
                             "be an ensemble: robonet model hybrid --objects ENSEMBLE.pt)")
        parts = member_states(state, str(path))
        models += [_model_part(part) for part in parts]
        made = (state.get("card") or {}).get("members") if kind(state) == ENSEMBLE else None
        runs += made if isinstance(made, list) and len(made) == len(parts) else \
            [{"train_config": part.get("train_config"), "step": part.get("step")} for part in parts]
    if len(models) == 1:
        slim = {**models[0], "card": {**info, **runs[0]}}
    else:
        slim = {"model_kind": ENSEMBLE, "members": models, "card": {**info, "members": runs}}
    dest = Path(dest)
    with atomic_path(dest) as tmp:
        torch.save(slim, tmp)
    return dest


def _model_part(state: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint's model (an ensemble's members), without training's state or a card."""
    if kind(state) == ENSEMBLE:
        return {"model_kind": ENSEMBLE, "members": [_model_part(m) for m in member_states(state)]}
    return {k: state[k] for k in ("model_kind", "model_config", "model") if k in state}


def write_hybrid(video: str | os.PathLike, objects: str | os.PathLike, dest: str | os.PathLike, radius: float,
                 info: dict[str, Any] | None = None) -> Path:
    """Write a video model's checkpoint and an object model's (or an ensemble's file) as one
    :class:`~robonet.models.hybrid.HybridVideoPredictor` to ``dest``, atomically, each file read
    once. Its card holds ``info`` (a name, the command), the parts' files and cards, the camera
    they share, the object models' planner weights and the radius. Parts whose cards name
    different cameras are refused (the object models' pixels are the video model's only on one
    camera), and each part is checked by building the hybrid before anything is written."""
    states = {"video": read_state(video), "objects": read_state(objects)}
    cards = {part: dict(state.get("card") or {}) for part, state in states.items()}
    cameras = {tuple(c.get("cameras") or ()) for c in cards.values()} - {()}
    if len(cameras) > 1:
        raise ModelError(f"{video} was trained with camera {', '.join(cards['video']['cameras'])} and {objects} "
                         f"with {', '.join(cards['objects']['cameras'])}: a hybrid needs both on one camera")
    card = {**(info or {}), "kind": HYBRID, "radius": float(radius),
            "parts": {"video": {"file": str(video), "card": cards["video"]},
                      "objects": {"file": str(objects), "card": cards["objects"]}},
            # The planner's cost weights its object models were measured with (their card's).
            **({"planner": cards["objects"]["planner"]} if "planner" in cards["objects"] else {}),
            **({"cameras": list(cameras.pop())} if cameras else {})}
    slim = {"model_kind": HYBRID, "video": _model_part(states["video"]), "objects": _model_part(states["objects"]),
            "radius": float(radius), "card": card}
    from_state(slim, f"{video} + {objects}")
    dest = Path(dest)
    with atomic_path(dest) as tmp:
        torch.save(slim, tmp)
    return dest
