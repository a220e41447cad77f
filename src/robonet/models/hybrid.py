"""A video model whose designated objects move as an object model says, through the same warps.

At 48x64 the video model's own warps moved a pushed object's pixel no better than copying
it (docs/models.md, rounds 1-19), while an object model, told the tool's commanded path,
predicts where the object goes (rounds 20-33). Here the object model's track becomes one
more warp source of the video model: each step, the previous frame translated by the
object's predicted step is composited over the video model's own prediction where the step
sweeps, within a few pixels of the object. The designated-pixel maps go through the same warps and
masks as the frame, so the planner's cost reads the object's motion from the maps as
before, and the frames show the push. The two models are trained apart; nothing here is
trained.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from robonet.models.choices import OBJECT_RADIUS
from robonet.models.ensemble import ModelEnsemble
from robonet.models.exceptions import ModelError
from robonet.models.object_motion import ObjectMotionModel
from robonet.models.pixel_maps import expected_pixels
from robonet.models.predictor import Rollout, VideoPredictor


def _members(objects: nn.Module) -> list[nn.Module]:
    return list(objects.members) if isinstance(objects, ModelEnsemble) else [objects]


class HybridVideoPredictor(nn.Module):
    """``video``'s rollouts with each designated object moved by ``objects`` (one object model,
    or an ensemble's mean track) inside ``radius`` pixels of it."""

    def __init__(self, video: VideoPredictor, objects: ObjectMotionModel | ModelEnsemble,
                 radius: float = OBJECT_RADIUS):
        super().__init__()
        members = _members(objects)
        if not isinstance(video, VideoPredictor) or not all(isinstance(m, ObjectMotionModel) for m in members):
            raise ModelError("a hybrid needs a video model and object models")
        if any(tuple(m.config.image_size) != tuple(video.config.image_size) for m in members):
            raise ModelError(f"the object models and the video model plan at different frame sizes "
                             f"({sorted({tuple(m.config.image_size) for m in members})} and "
                             f"{tuple(video.config.image_size)})")
        if not radius > 0:
            raise ModelError(f"an object's radius must be positive, got {radius}")
        self.video, self.objects, self.radius = video, objects, float(radius)

    @property
    def members(self) -> list[ObjectMotionModel]:
        """The object models whose mean track moves the objects."""
        return _members(self.objects)

    @property
    def config(self):  # noqa: ANN201 - the video model's: frame size, context, what it reads
        return self.video.config

    def tracks(self, frame: Tensor, starts: Tensor, footprints: Tensor) -> Tensor:
        """(N, T + 1, K, 2): the objects at ``starts`` (K, 2), then after each step of the N paths
        ``footprints`` (N, T + 1, 4), the members' mean."""
        track = torch.stack([m.track(frame, starts, footprints) for m in self.members]).mean(0)
        return torch.cat([starts.expand(track.shape[0], 1, -1, -1), track], dim=1)

    @torch.no_grad()
    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor, tool_points: Tensor, context_states: Tensor | None = None,
                objects: int | None = None) -> Rollout:
        """:meth:`VideoPredictor.predict` with the first ``objects`` designated pixels (all by
        default) taken as objects: ``pixel_maps`` (1, M, H, W) at the last context frame, shared
        by every sequence, and ``tool_points`` (N, context + T, 4), the commanded footprints with
        their heading, are required. The other designated pixels (a point on the tool) move by
        the video model's warps alone, and by an object's where its step sweeps them."""
        if pixel_maps is None or pixel_maps.dim() != 4 or pixel_maps.shape[0] != 1:
            raise ModelError("a hybrid needs the designated pixels' maps (1, M, H, W) at the last context frame")
        if tool_points is None or tool_points.dim() != 3 or tool_points.shape[-1] != 4:
            raise ModelError("a hybrid needs the tool's footprints (N, frames, 4): row, col, lowness, heading")
        horizon = future_actions.shape[1]
        count = pixel_maps.shape[1] if objects is None else objects
        if not 0 < count <= pixel_maps.shape[1]:
            raise ModelError(f"objects must be 1 to {pixel_maps.shape[1]}, got {objects}")
        starts = expected_pixels(pixel_maps[0, :count].float())
        # In float32 whatever the caller's autocast: the tracks are what the planner ranks by.
        with torch.autocast(context_frames.device.type, enabled=False):
            tracks = self.tracks(context_frames[0, -1].float(), starts, tool_points[:, -(horizon + 1):].float())
        return self.video.predict(context_frames, context_actions, future_actions, pixel_maps=pixel_maps,
                                  context_states=context_states,
                                  tool_points=tool_points[..., :3] if self.video.config.tool_points else None,
                                  object_tracks=tracks, object_radius=self.radius)
