"""Collecting many simulated trajectories: seeding, file names, resuming, worker processes."""

from __future__ import annotations

import json
import multiprocessing
import os
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from robonet.atomic import remove_stale
from robonet.collect import PolicyConfig, RecordConfig, record_file
from robonet.errors import RoboNetError
from robonet.folder_settings import check_folder_settings
from robonet.format.hdf5 import TrajectoryFile
from robonet.parallel import check_executor, follow, unguarded_script_safe
from robonet.progress import progress_bar
from robonet.sim.env import RobotCache, SimConfig
from robonet.sim.randomize import SceneRandomization, scene_randomization
from robonet.sim.robots import ROBOTS, robot_spec


@dataclass(frozen=True)
class Job:
    """One trajectory to write: which robot, its index (hence its seed), where."""

    robot: str
    index: int
    path: str


@dataclass
class CollectConfig:
    """Everything a collection run needs; the same config and seed give the same files."""

    robots: tuple[str, ...] = ("panda",)
    n_per_robot: int = 10
    seed: int = 0
    steps: int = 30
    image_size: tuple[int, int] = (96, 128)
    randomization: SceneRandomization = field(default_factory=SceneRandomization)
    policy: PolicyConfig = field(default_factory=PolicyConfig)

    def jobs(self, out_dir: str | os.PathLike) -> list[Job]:
        for name in self.robots:
            robot_spec(name)  # fail early on a typo
        return [Job(name, i, str(Path(out_dir) / trajectory_file(name, i)))
                for name in self.robots for i in range(self.n_per_robot)]

    def rng(self, job: Job) -> np.random.Generator:
        """The trajectory's own stream: independent of worker count and order."""
        return np.random.default_rng([self.seed, zlib.crc32(job.robot.encode()), job.index])


def trajectory_file(robot: str, index: int) -> str:
    """The file name a collection gives ``robot``'s ``index``-th trajectory."""
    return f"sim_{robot}_traj{index:05d}.hdf5"


class Lab:
    """One process's robots, built on first use: a compile costs 0.1-1 s, a reset nothing."""

    def __init__(self, config: CollectConfig):
        self.config = config
        self.robots = RobotCache()

    def run(self, job: Job) -> str:
        """Record the job's trajectory and write its file."""
        rng = self.config.rng(job)
        grippers = ROBOTS[job.robot].grippers
        gripper = grippers[int(rng.integers(len(grippers)))]
        robot = self.robots.get((job.robot, gripper), lambda: SimConfig(
            robot=job.robot, gripper=gripper, image_size=self.config.image_size,
            randomization=self.config.randomization))
        record_file(job.path, robot, self.config.policy.build(), rng, RecordConfig(self.config.steps))
        return job.path


_worker_lab: Lab | None = None


def _init_worker(config: CollectConfig) -> None:
    global _worker_lab
    follow(os.getppid())  # spawned: the parent is the job
    _worker_lab = Lab(config)


def _run_in_worker(job: Job) -> str:
    return _worker_lab.run(job)


def _run_on_cluster(item: tuple[CollectConfig, Job]) -> str:
    """A job on a cluster worker, whose robots are kept between the tasks of one config."""
    global _worker_lab
    config, job = item
    if _worker_lab is None or _worker_lab.config != config:
        _worker_lab = Lab(config)
    return _worker_lab.run(job)


class LabPool:
    """Worker processes, each keeping its own robots between batches of jobs."""

    def __init__(self, config: CollectConfig, workers: int):
        # spawn: each worker makes its own OpenGL context, never one inherited by fork.
        context = multiprocessing.get_context("spawn")
        with unguarded_script_safe():  # Pool starts its workers here
            self._pool = context.Pool(workers, initializer=_init_worker, initargs=(config,))

    def imap(self, jobs: Sequence[Job]) -> Iterator[str]:
        """Write the jobs' files, yielding paths in completion order."""
        return self._pool.imap_unordered(_run_in_worker, jobs)

    def close(self) -> None:
        self._pool.close()
        self._pool.join()

    def __enter__(self) -> LabPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_jobs(config: CollectConfig, jobs: Sequence[Job], workers: int = 1, executor: str = "local") -> Iterator[str]:
    """Write every job's file, yielding paths as they finish (in completion order; in job order
    on a cluster, ``executor="ray"``)."""
    if check_executor(executor) == "ray":
        from robonet.ray_cluster import ray_map

        yield from ray_map(_run_on_cluster, [(config, job) for job in jobs], workers if workers > 1 else None)
        return
    if workers <= 1 or len(jobs) <= 1:
        lab = Lab(config)
        for job in jobs:
            yield lab.run(job)
        return
    with LabPool(config, workers) as pool:
        yield from pool.imap(jobs)


SETTINGS_FILE = "collect.json"  # what a folder's files were made with, so a rerun resumes only like with like


def _settings(config: CollectConfig) -> dict:
    """What shapes each file; more robots or trajectories per robot extend a collection."""
    settings = asdict(config)
    del settings["robots"], settings["n_per_robot"]
    return json.loads(json.dumps(settings))


def check_settings(config: CollectConfig, out_dir: str | os.PathLike) -> None:
    """Refuse to resume a folder collected with other settings (its files would be skipped as
    done and reported collected); record the settings of a new one."""
    out = Path(out_dir)
    recorded = out / SETTINGS_FILE
    earlier = [] if recorded.exists() else sorted(out.glob("sim_*_traj*.hdf5"))
    if earlier:  # a folder from before settings were recorded: its frame size at least must agree
        with TrajectoryFile(earlier[0]) as f:
            size = f.frame_shape(0)[:2]
        if size != tuple(config.image_size):
            raise RoboNetError(f"{out}: holds {size[0]}x{size[1]} frames ({earlier[0].name}), now "
                               f"{config.image_size[0]}x{config.image_size[1]}; collect into another folder")
    check_folder_settings(recorded, _settings(config))


def pending(jobs: Sequence[Job]) -> list[Job]:
    """Jobs whose file does not exist yet (files appear only when complete)."""
    return [job for job in jobs if not os.path.exists(job.path)]


def collect_dataset(out_dir: str | os.PathLike, robots: Sequence[str] = ("panda",),
                    n_per_robot: int = 10, seed: int = 0, workers: int = 1,
                    cams: int | tuple[int, int] = 1, cameras: str = "named",
                    image_size: tuple[int, int] = (96, 128), steps: int = 30,
                    policy: PolicyConfig | None = None, progress: bool = False,
                    randomization: SceneRandomization | None = None, executor: str = "local") -> list[str]:
    """Write ``n_per_robot`` trajectories per robot into ``out_dir``; return all paths.

    ``cams`` is a count or a (min, max) range per trajectory; ``cameras`` is "named" (the
    120 fixed viewpoints) or "random" (a whole ``randomization``, when given, replaces both);
    ``policy`` defaults to Gaussian exploration with
    autograsp. Files already there are kept (a rerun resumes, with more robots or trajectories
    if asked; other settings are refused, see ``SETTINGS_FILE``); the same arguments always
    give the same trajectories, whatever ``workers`` is, and whether they run here or on a Ray
    cluster (``executor="ray"``, where ``workers`` sizes a local cluster).
    """
    n_cams = (cams, cams) if isinstance(cams, int) else tuple(cams)
    if randomization is None:
        randomization = scene_randomization("random", cameras, n_cams)
    config = CollectConfig(robots=tuple(robots), n_per_robot=n_per_robot, seed=seed,
                           steps=steps, image_size=image_size, policy=policy or PolicyConfig(),
                           randomization=randomization)
    jobs = config.jobs(out_dir)
    remove_stale(out_dir)  # files that killed writers left half-written (never named *.hdf5)
    check_settings(config, out_dir)
    todo = pending(jobs)
    with progress_bar(total=len(jobs), initial=len(jobs) - len(todo), unit="traj", desc="collect",
              disable=not progress) as bar:
        for _ in run_jobs(config, todo, workers, executor):
            bar.update()
    remove_stale(out_dir)  # of workers killed during the run, whose jobs were run again
    return [job.path for job in jobs]
