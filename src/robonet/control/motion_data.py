"""The object model's training data, from the simulator without rendering a video: at each
pushing start the oracle planner's first decision, and for every sequence its CEM sampled
the commanded footprints and where the object really went.

A start costs one rendered frame and the decision's 180 rollouts of physics (about 10 s of
one core here), where recording the same samples as video clips costs seconds each
(:func:`robonet.control.push_data.collect_candidate_data`). The samples are the planner's own
distribution: sweeps, near misses and pushes around the object.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from robonet.control.candidates import first_decision
from robonet.control.footprints import CommandedFootprints
from robonet.control.push_config import MOTION_DATA_SEED, push_planner
from robonet.control.tasks.push import PushScene, PushTask
from robonet.data.object_samples import MotionSamples
from robonet.models.configs import ObjectMotionConfig
from robonet.models.object_motion import object_glimpse
from robonet.parallel import map_progress, threads_per_worker
from robonet.planning import PlannerConfig


def start_samples(scene: PushScene, planner: PlannerConfig, group: int, glimpse: int) -> MotionSamples:
    """Every sequence of ``scene``'s first oracle decision as object-model samples of ``group``."""
    obs, candidates = first_decision(scene, planner)
    n = len(candidates.sequences)
    footprints = CommandedFootprints(scene, 1)(obs.actions, candidates.sequences).numpy()
    start = scene.object_pixel()[:1].astype(np.float32)
    frame = obs.frames[-1][None].float()
    crop = object_glimpse(frame, torch.from_numpy(start), glimpse).mul(255).round().byte().numpy()
    return MotionSamples(np.repeat(start, n, 0), footprints, np.repeat(crop, n, 0),
                         candidates.pixels[:, :, 0].astype(np.float32), np.full(n, group, np.int64))


@dataclass(frozen=True)
class _Job:
    task: PushTask
    path: str
    group: int
    planner: PlannerConfig
    glimpse: int
    threads: int


def _collect(job: _Job) -> str:
    if not os.path.exists(job.path):
        torch.set_num_threads(job.threads)
        scene = PushScene(job.task)
        try:
            start_samples(scene, job.planner, job.group, job.glimpse).save(job.path)
        finally:
            scene.close()
    return job.path


def collect_motion_samples(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int,
                           planner: PlannerConfig | None = None, seed: int = MOTION_DATA_SEED,
                           camera: str | None = None, config: ObjectMotionConfig | None = None,
                           workers: int | None = None, progress: bool = True) -> MotionSamples:
    """The samples of ``n_per_robot`` pushing starts per robot (tasks of ``seed``), one file per
    start in ``out_dir`` (``motion_<robot>_<i>.npz``): a collection stopped midway resumes, and
    one already made costs only reading. The default planner is the benchmark's."""
    planner = planner or push_planner()
    glimpse = (config or ObjectMotionConfig()).glimpse
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    threads = threads_per_worker(workers)
    jobs = [_Job(PushTask(robot, i, seed, camera=camera), str(out / f"motion_{robot}_{i:05d}.npz"),
                 k * n_per_robot + i, planner, glimpse, threads)
            for k, robot in enumerate(robots) for i in range(n_per_robot)]
    paths = list(map_progress(_collect, jobs, workers=workers, desc="object starts", unit="start",
                              progress=progress, min_items=2))
    return MotionSamples.concat([MotionSamples.load(p) for p in paths])
