"""The commanded tool's footprints, as a model that reads them (``PredictorConfig.tool_points``)
is given them while planning: computed from the robot's own command and the calibrated
camera, for the actions taken so far and for every sequence the planner tries."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from robonet.control.tasks.push import PushScene
from robonet.data.tracks import commanded_positions, footprints


class CommandedFootprints:
    """(N, context + T, 3) footprints of ``scene``'s tool at its last ``context`` frames and
    after each step of N sampled action sequences, as :func:`robonet.data.tracks.tool_footprints`
    computes them from a recorded file: the command plus the actions, clipped into the bounds,
    through the camera's matrix at the planning size."""

    def __init__(self, scene: PushScene, context: int):
        self.scene, self.context = scene, context

    def __call__(self, executed: Sequence[np.ndarray], sequences: np.ndarray) -> torch.Tensor:
        return self.from_command(self.scene.robot.commanded_pose[:3], executed, sequences)

    def from_command(self, now: np.ndarray, executed: Sequence[np.ndarray], sequences: np.ndarray) -> torch.Tensor:
        """The same from the command ``now`` (3,) the ``executed`` actions led to: the robot's
        own, or an earlier one for a replay of actions already taken."""
        robot = self.scene.robot
        low, high = robot.bounds.low[:3], robot.bounds.high[:3]
        # The recorded actions are as executed, so undoing them walks the command back exactly.
        past = [now]
        for action in reversed(list(executed)[-(self.context - 1):] if self.context > 1 else []):
            past.insert(0, past[0] - np.asarray(action)[:3])
        future = commanded_positions(now, np.asarray(sequences, np.float64), low, high)[:, 1:]
        history = np.broadcast_to(np.stack(past), (future.shape[0], len(past), 3))
        positions = np.concatenate([history, future], axis=1)
        return torch.from_numpy(footprints(self.scene.matrix, positions, float(low[2])))
