"""The simulator as a :class:`~robonet.planning.interface.Predictor`: the planner's upper bound.

Every sampled action sequence is rolled out in the physics from the current state, and the
designated pixels are the camera projections of the tracked bodies' true positions. Nothing
is rendered, so a rollout costs physics only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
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


@dataclass(frozen=True)
class PoseNoise:
    """An oracle that knows the tracked objects' poses only nearly: at every decision each
    free body is moved by a Gaussian draw of ``position`` metres in x and y and turned by one of
    ``yaw`` radians about the vertical before the sampled sequences are simulated, and the
    predicted tracks are shifted back so they start at the true pixel. How far from its
    simulator's 100% that leaves the planner says what a model that can know a push only to a
    pixel's fraction can hope for (docs/models.md, round 32)."""

    position: float = 0.0
    yaw: float = 0.0
    # One draw for the whole episode instead of one per decision: an error that repeats, as a
    # model's does, where a fresh one is corrected by the next decision.
    fixed: bool = False

    def __post_init__(self) -> None:
        if self.position < 0 or self.yaw < 0:
            raise ValueError(f"pose noise must be >= 0, got {self.position} m and {self.yaw} rad")

    def __bool__(self) -> bool:
        return bool(self.position or self.yaw)


class SimOracle:
    """Predicts by simulating: ``bodies`` are the MuJoCo bodies behind the designated pixels,
    ``matrix`` the camera's 3x4 projection at the planner's image ``size`` (H, W); ``noise``
    perturbs where it believes them (:class:`PoseNoise`, drawn from ``rng``)."""

    def __init__(self, robot: SimRobot, bodies: Sequence[int], matrix: np.ndarray, size: tuple[int, int],
                 noise: PoseNoise = PoseNoise(), rng: np.random.Generator | None = None):
        self.robot, self.bodies, self.matrix, self.size = robot, list(bodies), matrix, size
        self.noise, self.rng = noise, rng or np.random.default_rng(0)
        self._drawn: tuple[float, list[tuple[np.ndarray, float]]] | None = None
        model = robot.model
        joints = [int(model.body_jntadr[b]) for b in self.bodies]
        self._free = [int(model.jnt_qposadr[j]) for j in joints
                      if j >= 0 and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]

    def pixels(self) -> np.ndarray:
        return pixel_rc(self.matrix, self.robot.data.xpos[self.bodies])

    def _perturb(self) -> None:
        """Move and turn each free body by the noise's draw for this moment: one per decision
        (or per episode, ``fixed``), shared by every sequence and iteration of the planner."""
        data, turn = self.robot.data, np.empty(4)
        if self._drawn is None or (self._drawn[0] != data.time and not self.noise.fixed):
            draws = [(self.rng.normal(0.0, self.noise.position, 2), self.rng.normal(0.0, self.noise.yaw))
                     for _ in self._free]
            self._drawn = (data.time, draws)
        for adr, (move, yaw) in zip(self._free, self._drawn[1], strict=True):
            data.qpos[adr:adr + 2] += move
            mujoco.mju_mulQuat(turn, np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]),
                               data.qpos[adr + 3:adr + 7])
            data.qpos[adr + 3:adr + 7] = turn
        mujoco.mj_forward(self.robot.model, data)

    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None) -> OracleRollout:
        """Context frames, maps, states and footprints are ignored: the simulator's state is the context."""
        actions = future_actions.detach().cpu().double().numpy()
        n, t, _ = actions.shape
        start = truth = self.robot.get_state()
        pixels = np.empty((n, t, len(self.bodies), 2))
        shift = np.zeros((len(self.bodies), 2))
        try:
            if self.noise:
                true = self.pixels()
                self._perturb()
                shift, start = self.pixels() - true, self.robot.get_state()
            for i in range(n):
                self.robot.set_state(start)
                for k in range(t):
                    step_autograsp(self.robot, actions[i, k], k)
                    pixels[i, k] = self.pixels()
        finally:
            self.robot.set_state(truth)
        pixels -= shift
        return OracleRollout(None, point_maps(torch.from_numpy(pixels), self.size), pixels)
