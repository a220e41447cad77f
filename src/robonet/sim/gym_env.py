"""A ``gymnasium.Env`` over :class:`SimRobot`: RoboNet actions in, camera + state out."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from robonet.sim.env import SimConfig, SimRobot

# Largest delta per step the action space admits (x, y, z metres, yaw radians, gripper).
MAX_DELTA = np.array([0.05, 0.05, 0.1, np.pi / 8, 1.0], dtype=np.float32)


class RoboNetSimEnv(gym.Env):
    """One camera's frames and the 5-D RoboNet state; reward 0 (exploration data).

    Episodes truncate after ``max_steps``; ``info`` carries the tool pose and the finger
    sensor. ``env.robot.get_state()``/``set_state()`` save and restore the simulator.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, config: SimConfig | None = None, max_steps: int = 30,
                 render_mode: str | None = "rgb_array"):
        self.robot = SimRobot(config or SimConfig())
        self.max_steps = max_steps
        self.render_mode = render_mode
        height, width = self.robot.config.image_size
        bounds = self.robot.bounds
        # Normalised xyz lies in [0, 1] up to tracking error; the margin absorbs contacts.
        low = np.array([-0.5, -0.5, -0.5, bounds.low[3] - 0.5, bounds.low[4] - 0.5])
        high = np.array([1.5, 1.5, 1.5, bounds.high[3] + 0.5, bounds.high[4] + 0.5])
        self.observation_space = gym.spaces.Dict({
            "image": gym.spaces.Box(0, 255, (height, width, 3), np.uint8),
            "state": gym.spaces.Box(low, high, dtype=np.float64),
        })
        self.action_space = gym.spaces.Box(-MAX_DELTA, MAX_DELTA, dtype=np.float32)
        self._t = 0
        self._frame: np.ndarray | None = None

    def _observe(self) -> dict[str, np.ndarray]:
        self._frame = self.robot.images()[0]
        return {"image": self._frame, "state": self.robot.state()}

    def _info(self) -> dict[str, Any]:
        return {"tool_pose": self.robot.tool_pose(), "finger_sensor": self.robot.finger_sensor()}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        super().reset(seed=seed)
        self.robot.reset(self.np_random)
        self._t = 0
        return self._observe(), self._info()

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        self.robot.step(np.clip(np.asarray(action, dtype=np.float64), -MAX_DELTA, MAX_DELTA))
        self._t += 1
        return self._observe(), 0.0, not self.robot.healthy(), self._t >= self.max_steps, self._info()

    def render(self) -> np.ndarray | None:
        return self._frame

    def close(self) -> None:
        self.robot.close()
