"""Video prediction models and their building blocks; they take tensors and know no files.

Requires the ``torch`` extra. Names are imported on first use, so that importing the package
(as the ``robonet`` command does for its subcommands) does not pay for importing torch.
"""

from __future__ import annotations

from robonet.lazy import lazy_exports

_EXPORTS = {
    "apply_cdna": "cdna",
    "normalize_kernels": "cdna",
    "composite": "compositing",
    "count_params": "complexity",
    "macs_per_frame": "complexity",
    "InverseConfig": "configs",
    "ObjectMotionConfig": "configs",
    "ObjectMotionModel": "object_motion",
    "object_glimpse": "object_motion",
    "PredictorConfig": "configs",
    "config_names": "configs",
    "get_config": "configs",
    "register_config": "configs",
    "ConvLSTMCell": "convlstm",
    "ModelError": "exceptions",
    "l1_loss": "losses",
    "l2_loss": "losses",
    "pyramid_l1": "losses",
    "track_loss": "losses",
    "load_model": "loading",
    "card": "shipped",
    "pretrained": "shipped",
    "pretrained_names": "shipped",
    "pretrained_path": "shipped",
    "autocast": "precision",
    "to_channels_last": "precision",
    "Rollout": "predictor",
    "VideoPredictor": "predictor",
    "build": "loading",
    "inverse_sigmoid": "schedule",
    "flow_to_grid": "warping",
    "normalize_maps": "warping",
    "resize": "warping",
    "sample": "warping",
    "upsample_flow": "warping",
    "warp": "warping",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
