"""What the planner needs of a model: batched prediction that transports pixel maps."""

from __future__ import annotations

from typing import Protocol

from torch import Tensor


class Prediction(Protocol):
    frames: Tensor | None  # (N, T, C, H, W); None from a model that renders nothing (the sim oracle)
    maps: Tensor | None  # (N, T, M, H, W)
    # An ensemble's prediction may also carry ``member_maps`` (K, N, T, M, H, W), each of its
    # K models' own maps, for the planner's disagreement cost.


class Predictor(Protocol):
    """Any model with the video predictor's ``predict`` (the learned model, or the simulator).
    ``context_states`` (N or 1, context frames, S), the robot's state at each context frame,
    is given only where the robot reports it; a model that does not read states ignores it,
    and one written without the argument still plans where no states are reported.
    ``tool_points`` (N, context frames + T, 4), the commanded tool's footprints (row, col,
    lowness, heading), likewise: given where the camera is calibrated, used by a model that
    reads them."""

    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None) -> Prediction: ...
