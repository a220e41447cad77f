"""The one-step inverse model: which action takes the robot from the current image to the goal's.

The context frames, the current frame, the goal and the goal-minus-current difference are
stacked as channels, with two channels of pixel coordinates, and encoded together by strided
convolutions trained from scratch (no pretrained weights). Encoding them together rather
than each frame apart matters: the action depends on where the gripper is in one image
relative to the other, and the pixel difference shows exactly that. On 32 clips a
per-frame encoder whose feature maps were fused afterwards was still at the mean-action
error after 300 steps, at six times the cost per step; this one overfits them within
1000. The context actions join the code in the head: how the scene moved under known
actions tells it how image motion maps to actions from this viewpoint. The head regresses
the action in units of the training data's spread (``target_scale``), so x, y, z and yaw
weigh alike in the L1 loss. It is run in float32, not bf16 (see
:meth:`InverseModel.forward`). Learning starts after a plateau of a few hundred steps at
the zero-motion error (the network has to find the small gripper first), and from one
camera the axis along its line of sight is learned last and worst.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from robonet.models.configs import InverseConfig
from robonet.models.exceptions import ModelError


def _block(inputs: int, outputs: int, stride: int) -> list[nn.Module]:
    return [nn.Conv2d(inputs, outputs, 3, stride=stride, padding=1), nn.GroupNorm(8, outputs), nn.ReLU()]


class InverseModel(nn.Module):
    """Predicts the action towards a goal image from context (frame, action) pairs and the current frame."""

    def __init__(self, config: InverseConfig):
        super().__init__()
        self.config = config
        n = config.context_frames
        layers: list[nn.Module] = []
        # context frames, current, goal, goal - current; x and y coordinates
        width = config.image_channels * (n + 3) + 2
        for channels in config.channels:
            layers += _block(width, channels, 2)
            width = channels
        self.fusion = nn.Sequential(*layers)
        h, w = (size // 2 ** len(config.channels) for size in config.image_size)
        self.head = nn.Sequential(nn.Linear(width * h * w + n * config.action_dim, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, config.action_dim))
        # Spreads of the context actions and of the targets, set from the training data.
        self.register_buffer("action_scale", torch.ones(config.action_dim))
        self.register_buffer("target_scale", torch.ones(config.action_dim))

    def set_statistics(self, action_scale: Tensor, target_scale: Tensor) -> None:
        """Per-dimension spreads of the context actions and of the regression targets."""
        self.action_scale.copy_(action_scale.clamp_min(1e-6))
        self.target_scale.copy_(target_scale.clamp_min(1e-6))

    def forward(self, context_frames: Tensor, context_actions: Tensor, current: Tensor, goal: Tensor) -> Tensor:
        """The action in units of ``target_scale``: ``context_frames`` (B, n, C, H, W) in [0, 1]
        and ``context_actions`` (B, n, A) precede ``current`` (B, C, H, W); ``goal`` likewise.

        Callers run it in float32 (the inverse training task and the reaching controller
        do): under bf16 autocast this model did not learn at all (1500 steps on 160
        one-camera clips stayed at the zero-motion error, where float32 fell to two thirds
        of it)."""
        b, n = context_frames.shape[:2]
        if n != self.config.context_frames:
            raise ModelError(f"the model takes {self.config.context_frames} context frames, got {n}")
        h, w = current.shape[-2:]
        ys = torch.linspace(-1, 1, h, device=current.device)[:, None].expand(h, w)
        xs = torch.linspace(-1, 1, w, device=current.device)[None, :].expand(h, w)
        coords = torch.stack([xs, ys])[None].expand(b, 2, h, w)
        frames = torch.cat([context_frames.flatten(1, 2), current, goal], dim=1) - 0.5
        fused = torch.cat([frames, self.config.difference_gain * (goal - current), coords], dim=1)
        code = self.fusion(fused).flatten(1)
        actions = (context_actions / self.action_scale).flatten(1)
        return self.head(torch.cat([code, actions], dim=1))

    @torch.no_grad()
    def act(self, context_frames: Tensor, context_actions: Tensor, current: Tensor, goal: Tensor) -> Tensor:
        """The predicted action in the data's units (B, A)."""
        return self(context_frames, context_actions, current, goal) * self.target_scale
