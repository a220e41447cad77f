"""The simulated lab: MuJoCo arms on a randomised table top, writing RoboNet data.

Importing this package selects headless rendering (``MUJOCO_GL=egl`` unless set).
"""

from robonet.sim import _gl  # noqa: F401  (before anything imports mujoco)
from robonet.sim.cameras import NAMED_CAMERAS, CameraConfig, random_camera
from robonet.sim.dataset import CollectConfig, collect_dataset
from robonet.sim.env import SimConfig, SimRobot, SimState
from robonet.sim.exceptions import SimError
from robonet.sim.grippers import GRIPPERS, GripperSpec
from robonet.sim.randomize import SceneRandomization
from robonet.sim.robots import ROBOTS, RobotSpec, robot_spec

__all__ = [
    "GRIPPERS",
    "NAMED_CAMERAS",
    "ROBOTS",
    "CameraConfig",
    "CollectConfig",
    "GripperSpec",
    "RobotSpec",
    "SceneRandomization",
    "SimConfig",
    "SimError",
    "SimRobot",
    "SimState",
    "collect_dataset",
    "random_camera",
    "robot_spec",
]
