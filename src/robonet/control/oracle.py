"""The simulator as a :class:`~robonet.planning.interface.Predictor`: the planner's upper bound.

Every sampled action sequence is rolled out in the physics from the current state, and the
designated pixels are the camera projections of the tracked bodies' true positions. Nothing
is rendered, so a rollout costs physics only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from robonet.control.execute import step_autograsp
from robonet.planning.costs import point_maps
from robonet.projection import pixel_rc
from robonet.sim.env import SimRobot


@dataclass
class OracleRollout:
    frames: None
    maps: Tensor  # (N, T, M, H, W)
    pixels: np.ndarray  # (N, T, M, 2) true (row, col) of each tracked body


class SimOracle:
    """Predicts by simulating: ``bodies`` are the MuJoCo bodies behind the designated pixels,
    ``matrix`` the camera's 3x4 projection at the planner's image ``size`` (H, W)."""

    def __init__(self, robot: SimRobot, bodies: Sequence[int], matrix: np.ndarray, size: tuple[int, int]):
        self.robot, self.bodies, self.matrix, self.size = robot, list(bodies), matrix, size

    def pixels(self) -> np.ndarray:
        return pixel_rc(self.matrix, self.robot.data.xpos[self.bodies])

    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None) -> OracleRollout:
        """Context frames, maps, states and footprints are ignored: the simulator's state is the context."""
        actions = future_actions.detach().cpu().double().numpy()
        n, t, _ = actions.shape
        start = self.robot.get_state()
        pixels = np.empty((n, t, len(self.bodies), 2))
        try:
            for i in range(n):
                self.robot.set_state(start)
                for k in range(t):
                    step_autograsp(self.robot, actions[i, k], k)
                    pixels[i, k] = self.pixels()
        finally:
            self.robot.set_state(start)
        return OracleRollout(None, point_maps(torch.from_numpy(pixels), self.size), pixels)
