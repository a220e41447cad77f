"""The one episode runner of every control task: a policy acts on a task's scene for a
number of steps, scored from the simulator; and the summary of many episodes."""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonet.control.policies.base import Observation, Policy
from robonet.control.tasks.base import TaskScene
from robonet.media import save_gif


@dataclass
class EpisodeResult:
    task: str
    robot: str
    camera: str
    policy: str
    initial_distance: float  # metres, what the task measures success by
    final_distance: float
    success: bool
    replan_seconds: float  # median time the policy took to choose an action
    steps: int
    gif: str | None = None

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def run_episode(scene: TaskScene, policy: Policy, steps: int, gif: str | os.PathLike | None = None) -> EpisodeResult:
    """``steps`` decisions of ``policy`` on ``scene`` (after what the task's ``start`` gives it),
    each executed and observed; with ``gif``, the scene's view of every step is saved there.
    The scene is left as the episode ends: its owner closes it."""
    initial = scene.distance()
    frames, actions, states = scene.start()
    obs = Observation(frames, actions, 0, scene, scene.rng, states)
    shown, seconds = [], []  # views only for a GIF: drawing every frame is work no one looks at otherwise
    for t in range(1, steps + 1):
        obs.t = t
        began = time.perf_counter()
        choice = policy.act(obs)
        seconds.append(time.perf_counter() - began)
        if gif is not None:
            shown.append(scene.view(choice))
        executed = scene.step(choice.action, t)
        obs.record(executed, scene.observe(), scene.robot.state())
    final = scene.distance()
    path = None
    if gif is not None:
        shown.append(scene.view(None))
        path = str(save_gif(np.stack(shown), Path(gif), fps=4))
    return EpisodeResult(scene.name, scene.robot.config.robot, scene.camera_name, policy.name, initial, final,
                         final <= scene.radius, float(np.median(seconds)) if seconds else 0.0, steps, path)


def summarize(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Success rate, final distance (cm, mean and standard error), the start's distance and
    the median seconds per decision of some episodes."""
    final = np.array([r.final_distance for r in results]) * 100
    return {
        "tasks": len(results),
        "success": float(np.mean([r.success for r in results])),
        "final_distance_cm": float(final.mean()),
        "final_distance_se_cm": float(final.std(ddof=1) / np.sqrt(len(final))) if len(final) > 1 else 0.0,
        "initial_distance_cm": float(np.mean([r.initial_distance for r in results]) * 100),
        "replan_seconds": float(np.median([r.replan_seconds for r in results])),
    }
