"""The one contract of every control policy: what it sees at a step and what it chooses.

Exploration policies that record training data (:mod:`robonet.collect.policies`) are a
different thing: they see the robot's state only and describe themselves for the files'
metadata. A control policy sees camera frames and a goal, as a deployed one would.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from robonet.control.tasks.base import TaskScene


@dataclass
class Observation:
    """What a policy may use at its ``t``-th decision (from 1): the camera's frames so far in
    the task's form (the latest is the current one), the actions executed between them
    (as executed, 5-D with the gripper), the robot's RoboNet state at each frame (its
    proprioception, as a deployed robot reports it), the episode's random stream (the same
    for every policy on a task), and the task's live scene. The scene gives the goal as a user would
    pose it (a goal image, goal pixels); only an oracle or a tracker looks inside its
    simulator."""

    frames: list[Any]
    actions: list[np.ndarray]
    t: int
    scene: TaskScene
    rng: np.random.Generator
    states: list[np.ndarray] = field(default_factory=list)

    def record(self, action: np.ndarray, frame: Any, state: np.ndarray) -> None:
        """The step just taken: its action as executed, and the frame and state after it."""
        self.actions.append(action)
        self.frames.append(frame)
        self.states.append(state)


@dataclass
class Choice:
    """A policy's decision: the command (4-D Cartesian delta, or 5-D with the gripper), and
    for planners where they believe the designated pixels are (M, 2) and their planned
    future positions (T, M, 2), for the episode's GIF, and the whole planned sequence
    (T, A) whose first action the command is."""

    action: np.ndarray
    belief: np.ndarray | None = None
    track: np.ndarray | None = None
    plan: np.ndarray | None = None


class Policy(ABC):
    """Maps an :class:`Observation` to a :class:`Choice`; ``name`` labels its results."""

    name: str

    @abstractmethod
    def act(self, obs: Observation) -> Choice:
        """The decision for this step."""
