"""The simulated lab: MuJoCo arms on a randomised table top, writing RoboNet data.

Importing this package selects headless rendering (``MUJOCO_GL=egl`` unless set) before
any of its modules loads MuJoCo. Names load lazily so that ``robonet --help`` stays fast.
"""

from __future__ import annotations

from robonet.lazy import lazy_exports
from robonet.sim import _gl  # noqa: F401

_EXPORTS = {
    "NAMED_CAMERAS": "cameras", "DRAWN_CAMERAS": "cameras", "PLACED_CAMERAS": "cameras",
    "CameraConfig": "cameras", "random_camera": "cameras",
    "CollectConfig": "collection", "collect_dataset": "collection",
    "SimConfig": "env", "SimRobot": "env", "SimState": "env",
    "SimError": "exceptions",
    "GRIPPERS": "grippers", "GripperSpec": "grippers",
    "SceneRandomization": "randomize",
    "ROBOTS": "robots", "RobotSpec": "robots", "robot_spec": "robots",
    "RoboNetSimEnv": "gym_env",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
