"""Robot arms: their model files, home postures, grippers and workspaces."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from robonet.sim.assets import load_part, robosuite_assets
from robonet.sim.exceptions import SimError
from robonet.sim.widowx import build_arm


@dataclass(frozen=True)
class RobotSpec:
    """An arm as the simulated lab uses it.

    ``home_qpos`` lists every joint of the model file in order (both arms for Baxter);
    joints whose names start with a prefix in ``frozen_prefixes`` are held at home by
    stiff springs. ``workspace_low``/``workspace_high`` bound the tool point (x, y, z, in
    metres, table-centred) and ``reach_z`` is the tool height the home posture is mapped to
    when the arm is placed behind the table, unless ``base_z`` fixes the base height
    (an arm standing on the table top).
    """

    name: str
    load: Callable[[], mujoco.MjSpec]
    home_qpos: tuple[float, ...]
    grippers: tuple[str, ...]
    hand_body: str = "right_hand"
    frozen_prefixes: tuple[str, ...] = ()
    workspace_low: tuple[float, float, float] = (-0.17, -0.2, 0.015)
    workspace_high: tuple[float, float, float] = (0.17, 0.2, 0.25)
    yaw_range: tuple[float, float] = (-np.pi / 2, np.pi / 2)
    reach_z: float = 0.2
    base_z: float | None = None

    @property
    def default_gripper(self) -> str:
        return self.grippers[0]


def _robosuite(name: str) -> Callable[[], mujoco.MjSpec]:
    def load() -> mujoco.MjSpec:
        spec = load_part(robosuite_assets() / "robots" / name / "robot.xml")
        # The arm is moved by the tool weld, not by the file's torque motors.
        for actuator in list(spec.actuators):
            spec.delete(actuator)
        return spec

    return load


_PI = np.pi
ROBOTS: dict[str, RobotSpec] = {
    r.name: r
    for r in (
        RobotSpec("sawyer", _robosuite("sawyer"), (0, -1.18, 0, 2.18, 0, 0.57, -1.57),
                  grippers=("rethink", "panda")),
        RobotSpec("panda", _robosuite("panda"),
                  (0, _PI / 16, 0, -_PI / 2 - _PI / 3, 0, _PI - 0.2, _PI / 4),
                  grippers=("panda", "rethink")),
        RobotSpec("kuka", _robosuite("iiwa"), (0, 0.65, 0, -1.89, 0, 0.6, 0),
                  grippers=("robotiq140", "panda")),
        RobotSpec("baxter", _robosuite("baxter"),
                  (0.403, -0.636, 0.114, 1.432, 0.735, 1.205, -0.269,
                   -0.403, -0.636, -0.114, 1.432, -0.735, 1.205, 0.269),
                  grippers=("rethink", "panda"), frozen_prefixes=("left_",)),
        RobotSpec("ur5e", _robosuite("ur5e"), (-0.47, -1.735, 2.48, -2.275, -1.59, -1.991),
                  grippers=("robotiq140", "jaco3")),
        RobotSpec("widowx", build_arm, (0, -0.3, 0.6, 1.27, 0),
                  grippers=("widowx", "widowx_wide"), hand_body="wrist_roll_link",
                  workspace_low=(-0.11, -0.14, 0.01), workspace_high=(0.11, 0.14, 0.16),
                  base_z=0.0),
    )
}


def robot_spec(name: str) -> RobotSpec:
    """The registered robot called ``name``."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise SimError(f"unknown robot {name!r}; known: {', '.join(ROBOTS)}") from None
