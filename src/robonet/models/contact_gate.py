"""The designated-pixel maps' contact gate: how likely each map's point moves in a step.

Without it an object's pixel moves through the same flow field as the tool passing beside
it, and planners found sweeps that move a still object's pixel as far as a real push
(docs/models.md, rounds 9-12). The predictor moves each map by its gate's share and leaves
the rest where it was; the frames never pass through it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from robonet.models.configs import PredictorConfig
from robonet.models.pixel_maps import expected_pixels
from robonet.models.warping import glimpses

# Initial logit: open (0.98), so a model the gate is added to first moves its maps as before,
# and the gate's own loss closes it where points stay still.
OPEN_LOGIT = 4.0
HIDDEN = 64
# A patch of the frame this many pixels square around each map's point, a third of the 48x64
# frame's width, so that an arm about to touch the object is in it.
GLIMPSE = 16


class ContactGate(nn.Module):
    """Reads, per map: what lies under it (the trunk's finest features and the frame's colour,
    weighted by the map), a glimpse of the frame around its point through a small network of
    its own, the bottleneck's mean (where the arm is) and the step's action, since contact is
    about the tool's motion relative to the point. The trunk's features alone told moving steps
    from still ones little better than chance (ROC AUC 0.70, docs/models.md round 13).

    ``sharpness`` multiplies the gate's logit: 1 as trained; above 1 (a planner's choice, not
    a weight) pushes each gate towards 0 or 1, so that a push the model half believes moves
    the map little."""

    def __init__(self, config: PredictorConfig):
        super().__init__()
        self.sharpness = 1.0
        chans, c = config.channels, config.image_channels
        self.glimpse = nn.Sequential(
            nn.Conv2d(c, 16, 3, stride=2, padding=1), nn.LeakyReLU(0.2),
            nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.LeakyReLU(0.2), nn.Flatten())
        inputs = chans[0] + c + chans[-1] + config.action_dim + 32 * (GLIMPSE // 4) ** 2
        self.head = nn.Sequential(nn.Linear(inputs, HIDDEN), nn.LeakyReLU(0.2), nn.Linear(HIDDEN, 1))
        nn.init.zeros_(self.head[-1].weight)
        nn.init.constant_(self.head[-1].bias, OPEN_LOGIT)

    def forward(self, levels: list[Tensor], frame: Tensor, action: Tensor, maps: Tensor) -> Tensor:
        """(B, M) probabilities for ``maps`` (B, M, H, W) on ``frame`` (B, C, H, W), given the
        trunk's ``levels`` (bottleneck first) and the step's scaled ``action`` (B, A)."""
        fine = levels[-1].float()
        maps = maps.float()
        b, m = maps.shape[:2]
        # The maps summed into the finest level's cells, so each weighs that level's features.
        cells = F.adaptive_avg_pool2d(maps, fine.shape[-2:]) * (maps[0, 0].numel() / fine[0, 0].numel())
        under = torch.einsum("bmhw,bchw->bmc", cells, fine)
        colour = torch.einsum("bmhw,bchw->bmc", maps, frame.float())
        patches = glimpses(frame.float(), expected_pixels(maps), GLIMPSE)
        seen = self.glimpse(patches.flatten(0, 1)).float().view(b, m, -1)
        scene = torch.cat([levels[0].float().mean(dim=(-2, -1)), action.float()], dim=-1)
        x = torch.cat([under, colour, scene[:, None].expand(-1, m, -1), seen], dim=-1)
        return torch.sigmoid(self.sharpness * self.head(x).float().squeeze(-1))
