"""Video prediction models and their building blocks; they take tensors and know no files.

Requires the ``torch`` extra. Names are imported on first use, so that importing the package
(as the ``robonet`` command does for its subcommands) does not pay for importing torch.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "apply_cdna": "cdna",
    "normalize_kernels": "cdna",
    "composite": "compositing",
    "count_params": "complexity",
    "macs_per_frame": "complexity",
    "PredictorConfig": "configs",
    "config_names": "configs",
    "get_config": "configs",
    "register_config": "configs",
    "ConvLSTMCell": "convlstm",
    "ModelError": "exceptions",
    "l1_loss": "losses",
    "l2_loss": "losses",
    "autocast": "precision",
    "to_channels_last": "precision",
    "Rollout": "predictor",
    "VideoPredictor": "predictor",
    "build": "predictor",
    "inverse_sigmoid": "schedule",
    "flow_to_grid": "warping",
    "normalize_maps": "warping",
    "resize": "warping",
    "sample": "warping",
    "upsample_flow": "warping",
    "warp": "warping",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)


def __dir__() -> list[str]:
    return __all__
