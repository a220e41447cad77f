"""The commanded tool's footprints, as a model that reads them (``PredictorConfig.tool_points``)
is given them while planning: computed from the robot's own command and the calibrated
camera, for the actions taken so far and for every sequence the planner tries."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from robonet.control.tasks.push import PushScene
from robonet.data.tracks import commanded_positions, footprints, headings


class CommandedFootprints:
    """(N, context + T, 4) footprints of ``scene``'s tool
    (:data:`robonet.data.tracks.FOOTPRINT_COLUMNS`) at its last ``context`` frames and after
    each step of N sampled action sequences, as :func:`robonet.data.tracks.tool_footprints`
    computes the first three from a recorded file: the command plus the actions, clipped into
    the bounds, through the camera's matrix at the planning size."""

    def __init__(self, scene: PushScene, context: int):
        self.scene, self.context = scene, context

    def __call__(self, executed: Sequence[np.ndarray], sequences: np.ndarray) -> torch.Tensor:
        return self.from_command(self.scene.robot.commanded_pose, executed, sequences)

    def from_command(self, now: np.ndarray, executed: Sequence[np.ndarray], sequences: np.ndarray) -> torch.Tensor:
        """The same from the command ``now`` (x, y, z, yaw, and any more that are ignored) the
        ``executed`` actions led to: the robot's own, or an earlier one for a replay of actions
        already taken."""
        robot = self.scene.robot
        low, high = robot.bounds.low[:4], robot.bounds.high[:4]
        now = np.asarray(now, np.float64)[:4]
        # The recorded actions are as executed, so undoing them walks the command back exactly.
        past = [now]
        for action in reversed(list(executed)[-(self.context - 1):] if self.context > 1 else []):
            past.insert(0, past[0] - np.asarray(action)[:4])
        future = commanded_positions(now, np.asarray(sequences, np.float64), low, high)[:, 1:]
        history = np.broadcast_to(np.stack(past), (future.shape[0], len(past), 4))
        poses = np.concatenate([history, future], axis=1)
        matrix = self.scene.matrix
        points = footprints(matrix, poses[..., :3], float(low[2]))
        return torch.from_numpy(np.concatenate([points, headings(matrix, poses)[..., None]], axis=-1))
