"""The gymnasium wrapper passes gymnasium's own checker."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("robonet.sim.env")  # sets MUJOCO_GL before MuJoCo loads
pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from robonet.sim import SimConfig  # noqa: E402
from robonet.sim.gym_env import RoboNetSimEnv  # noqa: E402


def test_gymnasium_checker_passes():
    env = RoboNetSimEnv(SimConfig(robot="widowx", image_size=(48, 64)), max_steps=5)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (48, 64, 3)
    for step in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated and truncated == (step == 4)
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(env.render(), obs["image"])
    env.close()
