"""Executing Cartesian actions the way RoboNet's data was collected: the gripper follows autograsp.

Planners and learned models choose ``[dx, dy, dz, dyaw]`` (the 4-D action space of
autograsp data); the primitive decides the gripper from the height and the finger sensor.
"""

from __future__ import annotations

import numpy as np

from robonet.collect import Autograsp, Observation, Robot

_AUTOGRASP = Autograsp()


def step_autograsp(robot: Robot, action: np.ndarray, t: int = 0) -> np.ndarray:
    """Apply the Cartesian part of ``action`` with the autograsp gripper; returns the action
    as executed (5-D, after clipping)."""
    obs = Observation(robot.state(), robot.finger_sensor(), robot.gripper_command, t)
    command = np.concatenate([np.asarray(action, dtype=np.float64)[:4], [_AUTOGRASP.gripper(obs)]])
    return robot.step(command)
