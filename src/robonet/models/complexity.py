"""What a config costs: parameters, and multiply-adds per predicted frame, counted not estimated."""

from __future__ import annotations

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from robonet.models.configs import PredictorConfig
from robonet.models.inverse import InverseModel
from robonet.models.predictor import VideoPredictor


def count_params(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def macs_per_frame(model: VideoPredictor, image_size: tuple[int, int] | None = None) -> int:
    """Multiply-adds the model spends on one more predicted frame (one sample).

    Counted by ``FlopCounterMode`` over real :meth:`VideoPredictor.predict` calls: the
    difference between a 2-step and a 1-step rollout, so the context warm-up drops out. The
    counter sees convolutions and matrix products (the arithmetic that matters); elementwise
    work (LSTM gates, warping, compositing) is not counted.
    """
    cfg: PredictorConfig = model.config
    h, w = image_size or cfg.image_size
    param = next(model.parameters())
    frames = torch.rand(1, cfg.context_frames, cfg.image_channels, h, w, device=param.device)
    actions = torch.zeros(1, cfg.context_frames - 1, cfg.action_dim, device=param.device)
    states = (
        torch.zeros(1, cfg.context_frames, cfg.state_dim, device=param.device)
        if cfg.use_state else None
    )

    def flops(horizon: int) -> int:
        future = torch.zeros(1, horizon, cfg.action_dim, device=param.device)
        points = (torch.zeros(1, cfg.context_frames + horizon, 3, device=param.device)
                  if cfg.tool_points else None)
        with FlopCounterMode(display=False) as counter:
            model.predict(frames, actions, future, context_states=states, tool_points=points)
        return counter.get_total_flops()

    return (flops(2) - flops(1)) // 2


def macs_per_action(model: InverseModel) -> int:
    """Multiply-adds the inverse model spends on one action (one sample), counted alike."""
    cfg = model.config
    h, w = cfg.image_size
    param = next(model.parameters())
    frames = torch.rand(1, cfg.context_frames, cfg.image_channels, h, w, device=param.device)
    image = torch.rand(1, cfg.image_channels, h, w, device=param.device)
    with FlopCounterMode(display=False) as counter:
        model.act(frames, torch.zeros(1, cfg.context_frames, cfg.action_dim, device=param.device), image, image)
    return counter.get_total_flops() // 2
