"""Safety bounds of a robot's end effector and the RoboNet state normalisation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Bounds:
    """Per-dimension limits of (x, y, z, yaw, gripper); xyz in metres, yaw in radians."""

    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=np.float64).reshape(5)
        high = np.asarray(self.high, dtype=np.float64).reshape(5)
        if np.any(high <= low):
            raise ValueError(f"bounds need low < high in every dimension: {low} / {high}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def clip_pose(self, pose: np.ndarray) -> np.ndarray:
        """An (x, y, z, yaw) pose clipped into the bounds."""
        return np.clip(np.asarray(pose, dtype=np.float64), self.low[:4], self.high[:4])

    def normalize_xyz(self, xyz: np.ndarray) -> np.ndarray:
        """xyz mapped so that the bounds become [0, 1] (RoboNet's stored state)."""
        return (np.asarray(xyz) - self.low[:3]) / (self.high[:3] - self.low[:3])

    def denormalize_xyz(self, xyz: np.ndarray) -> np.ndarray:
        return self.low[:3] + np.asarray(xyz) * (self.high[:3] - self.low[:3])

    def state(self, pose: np.ndarray, gripper: float) -> np.ndarray:
        """The 5-D RoboNet state: normalised xyz, raw yaw, gripper value."""
        pose = np.asarray(pose, dtype=np.float64)
        return np.concatenate([self.normalize_xyz(pose[:3]), pose[3:4], [gripper]])
