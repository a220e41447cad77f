"""Training data for the reaching task: exploration in the reaching lab's scenes."""

from __future__ import annotations

import os
from collections.abc import Sequence

from robonet.sim import collect_dataset
from robonet.sim.randomize import scene_randomization


def collect_training_data(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int,
                          cameras: Sequence[str], seed: int = 0, workers: int = 1, steps: int = 30,
                          image_size: tuple[int, int] = (48, 64), scene: str = "plain",
                          progress: bool = True) -> list[str]:
    """Exploration trajectories filmed by every one of ``cameras`` (named viewpoints), so that
    a viewpoint left out of them is one the model never saw, in ``scene`` (see
    :func:`~robonet.sim.randomize.scene_randomization`). Files already there are kept."""
    return collect_dataset(out_dir, robots, n_per_robot, seed=seed, workers=workers, image_size=image_size,
                           steps=steps, progress=progress, randomization=scene_randomization(scene, cameras))
