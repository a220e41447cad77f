"""Errors raised by the simulated lab."""

from robonet.format.exceptions import RoboNetError


class SimError(RoboNetError):
    """A scene, robot or gripper cannot be built or run."""
