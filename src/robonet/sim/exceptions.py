"""Errors raised by the simulated lab."""

from robonet.errors import RoboNetError


class SimError(RoboNetError):
    """A scene, robot or gripper cannot be built or run."""
