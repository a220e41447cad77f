"""The base of every control task's live scene: what the episode runner resets, steps,
observes and scores (:func:`robonet.control.episode.run_episode`)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from robonet.control.policies.base import Choice
from robonet.sim.env import SimRobot


class TaskScene(ABC):
    """One task, set up in its simulator: a robot filmed by one camera, a goal, and the
    distance that success is measured by (metres, success within ``radius``)."""

    name: str  # the task's, e.g. "panda-03"
    robot: SimRobot
    camera_name: str
    radius: float
    rng: np.random.Generator  # the episode's random stream
    _last: np.ndarray | None = None  # the frame observe() saw last, for view()

    @abstractmethod
    def start(self) -> tuple[list[Any], list[np.ndarray], list[np.ndarray]]:
        """The frames, executed actions and robot states (one per frame) a policy sees before
        its first decision."""

    @abstractmethod
    def step(self, action: np.ndarray, t: int) -> np.ndarray:
        """Execute the ``t``-th decision's action; return it as executed (5-D)."""

    @abstractmethod
    def frame(self) -> np.ndarray:
        """The camera's (H, W, 3) uint8 view now."""

    def policy_frame(self, frame: np.ndarray) -> Any:
        """``frame`` in the form the task's policies take (as rendered, unless a task says otherwise)."""
        return frame

    def observe(self) -> Any:
        """The current camera frame in the form the task's policies take."""
        self._last = self.frame()
        return self.policy_frame(self._last)

    def last_frame(self) -> np.ndarray:
        """The frame :meth:`observe` saw last (rendered now if it has not run)."""
        return self._last if self._last is not None else self.frame()

    @abstractmethod
    def distance(self) -> float:
        """What success is measured by, metres (e.g. the object's distance to its goal)."""

    @abstractmethod
    def view(self, choice: Choice | None) -> np.ndarray:
        """(H, W, 3) uint8: the last observed frame as a GIF shows it, with the goal and,
        where given, the policy's choice drawn on it."""

    @abstractmethod
    def close(self) -> None:
        """Free what the scene alone holds (a robot shared between tasks stays open)."""
