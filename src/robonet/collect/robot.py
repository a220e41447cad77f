"""The contract between the collection code and an arm, real or simulated."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from robonet.collect.bounds import Bounds

# Gripper commands are binarised: at or above zero closes, below opens.
GRIPPER_OPEN, GRIPPER_CLOSE = -1.0, 1.0


class Robot(ABC):
    """An arm driven in RoboNet's action space.

    An action is a Cartesian delta of the commanded end-effector pose plus a gripper
    command, ``[dx, dy, dz, dyaw, gripper]``. :meth:`step` clips the new commanded pose
    into :attr:`bounds`, binarises the gripper and blocks until the arm has moved
    (:meth:`move_to`). Subclasses implement the hardware (or simulator) side.
    """

    def __init__(self, bounds: Bounds):
        self.bounds = bounds
        self._command = np.zeros(4)
        self._gripper_command = GRIPPER_OPEN

    # -- the hardware side -------------------------------------------------------------
    @abstractmethod
    def _reset(self, rng: np.random.Generator) -> None:
        """Bring the arm (and the scene) to a fresh start, gripper open."""

    @abstractmethod
    def move_to(self, pose: np.ndarray, close_gripper: bool) -> None:
        """Drive the end effector to ``pose`` (x, y, z, yaw); block until there or timed out."""

    @abstractmethod
    def tool_pose(self) -> np.ndarray:
        """The measured (x, y, z, yaw) of the end effector."""

    @abstractmethod
    def gripper_value(self) -> float:
        """The measured gripper opening, within ``bounds.low[4]`` (open) .. ``high[4]`` (closed)."""

    @abstractmethod
    def images(self) -> list[np.ndarray]:
        """One (H, W, 3) uint8 RGB frame per camera."""

    @abstractmethod
    def joint_positions(self) -> np.ndarray:
        """The arm's joint angles."""

    @abstractmethod
    def metadata(self) -> dict[str, Any]:
        """RoboNet metadata of the current episode: ``robot``, ``gripper``,
        ``camera_configuration``, ``camera_type``, ``background``, ``bin_type``,
        ``bin_insert``, ``object_classes``, ``environment_size``."""

    # -- optional sensors ----------------------------------------------------------------
    def joint_velocities(self) -> np.ndarray | None:
        return None

    def finger_sensor(self) -> float:
        """1.0 while the fingers touch something, else 0.0 (0.0 when there is no sensor)."""
        return 0.0

    def annotations(self) -> dict[str, np.ndarray]:
        """Per-step ground truth stored beside the trajectory, keyed by HDF5 path."""
        return {}

    def healthy(self) -> bool:
        """False once the episode can no longer be trusted (a fault, a simulator blow-up)."""
        return True

    # -- the collection side ---------------------------------------------------------------
    def reset(self, rng: np.random.Generator) -> None:
        self._reset(rng)
        self._command = self.bounds.clip_pose(self.tool_pose())
        self._gripper_command = GRIPPER_OPEN

    def step(self, action: np.ndarray) -> np.ndarray:
        """Apply ``action`` and return it as executed: the delta after clipping, and the
        binarised gripper command."""
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape[0] != 5:
            raise ValueError(f"actions are [dx, dy, dz, dyaw, gripper], got {action.shape[0]} values")
        target = self.bounds.clip_pose(self._command + action[:4])
        applied = np.concatenate([target - self._command, [binarize_gripper(action[4])]])
        self._command = target
        self._gripper_command = applied[4]
        self.move_to(target, applied[4] == GRIPPER_CLOSE)
        return applied

    @property
    def commanded_pose(self) -> np.ndarray:
        return self._command.copy()

    @property
    def gripper_command(self) -> float:
        return self._gripper_command

    def state(self) -> np.ndarray:
        """The 5-D RoboNet state (docs/format.md)."""
        return self.bounds.state(self.tool_pose(), self.gripper_value())


def binarize_gripper(command: float) -> float:
    return GRIPPER_CLOSE if command >= 0 else GRIPPER_OPEN
