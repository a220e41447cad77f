"""Video prediction models and their building blocks; they take tensors and know no files.

Requires the ``torch`` extra.
"""

from robonet.models.cdna import apply_cdna, normalize_kernels
from robonet.models.complexity import count_params, macs_per_frame
from robonet.models.compositing import composite
from robonet.models.configs import PredictorConfig, config_names, get_config, register_config
from robonet.models.convlstm import ConvLSTMCell
from robonet.models.exceptions import ModelError
from robonet.models.losses import l1_loss, l2_loss
from robonet.models.precision import autocast, to_channels_last
from robonet.models.predictor import Rollout, VideoPredictor
from robonet.models.schedule import inverse_sigmoid
from robonet.models.warp import flow_to_grid, normalize_maps, sample, upsample_flow, warp


def build(config: str | PredictorConfig) -> VideoPredictor:
    """A freshly initialised predictor for a config or a registered config's name."""
    return VideoPredictor(get_config(config) if isinstance(config, str) else config)


__all__ = [
    "ConvLSTMCell",
    "ModelError",
    "PredictorConfig",
    "Rollout",
    "VideoPredictor",
    "apply_cdna",
    "autocast",
    "build",
    "composite",
    "config_names",
    "count_params",
    "flow_to_grid",
    "get_config",
    "inverse_sigmoid",
    "l1_loss",
    "l2_loss",
    "macs_per_frame",
    "normalize_kernels",
    "normalize_maps",
    "register_config",
    "sample",
    "to_channels_last",
    "upsample_flow",
    "warp",
]
