"""The reaching benchmark (``robonet bench reach``): random, oracle and inverse-model policies
on seeded goal-image tasks, on the training views and on a view the model never saw."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace

from robonet.control.episode import EpisodeResult, run_episode, summarize
from robonet.control.policies.base import Policy
from robonet.control.policies.reach import InverseController, RandomReacher, StraightReacher
from robonet.control.tasks.reach import HELDOUT_CAMERA, TRAIN_CAMERAS, ReachConfig, ReachTask, make_tasks, open_scene
from robonet.models.inverse import InverseModel
from robonet.progress import progress_bar
from robonet.sim.env import RobotCache


def run_reach_episodes(robots: RobotCache, tasks: Sequence[ReachTask], policy: Policy, config: ReachConfig,
                       gifs: dict[ReachTask, str] | None = None, progress: bool = True,
                       desc: str | None = None) -> list[EpisodeResult]:
    """One episode of ``policy`` per task on the cache's robots; a GIF for the tasks in ``gifs``."""
    gifs = gifs or {}
    return [run_episode(open_scene(robots, task, config), policy, config.steps, gifs.get(task))
            for task in progress_bar(tasks, desc=desc or policy.name, unit="episode", disable=not progress)]


def evaluate_reaching(model: InverseModel | None, robots: Sequence[str], n_tasks: int = 10,
                      seen_cameras: Sequence[str] = TRAIN_CAMERAS, heldout_camera: str = HELDOUT_CAMERA,
                      config: ReachConfig | None = None, seed: int = 0, gif_dir: str | os.PathLike | None = None,
                      gifs_per_row: int = 2, progress: bool = True) -> list[dict]:
    """Random and oracle rows on the seen-view tasks, and with a model, its rows on the seen
    views and on the held-out one (the same start and goal poses, scenes and seeds). One
    dict per (policy, view, robot) and per (policy, view) over all robots, with the
    :func:`~robonet.control.episode.summarize` figures (distances in cm)."""
    config = config or ReachConfig()
    seen = make_tasks(robots, n_tasks, seen_cameras, seed)
    held = [replace(task, camera=heldout_camera) for task in seen]
    runs: list[tuple[Policy, str, list[ReachTask]]] = [(RandomReacher(config), "seen", seen),
                                                       (StraightReacher(config), "seen", seen)]
    if model is not None:
        controller = InverseController(model, config)
        runs += [(controller, "seen", seen), (controller, "heldout", held)]
    cache = RobotCache()
    rows = []
    try:
        for policy, view, tasks in runs:
            gifs = {}
            if gif_dir is not None:
                os.makedirs(gif_dir, exist_ok=True)
                gifs = {task: os.path.join(gif_dir, f"{policy.name}_{view}_{robot}_task{task.seed}.gif")
                        for robot in robots for task in [t for t in tasks if t.robot == robot][:gifs_per_row]}
            episodes = run_reach_episodes(cache, tasks, policy, config, gifs, progress,
                                          desc=f"{policy.name} ({view} view)")
            for robot in [*robots, "all"]:
                mine = [e for e in episodes if robot in ("all", e.robot)]
                rows.append({"policy": policy.name, "view": view, "robot": robot, **summarize(mine)})
    finally:
        cache.close()
    return rows


def format_rows(rows: Sequence[dict]) -> str:
    """The rows as a fixed-width table: success rate and final distance (mean +- s.e.)."""
    lines = [f"{'policy':<8} {'view':<8} {'robot':<8} {'episodes':>8} {'success':>8} {'final distance (cm)':>20}"]
    for r in rows:
        lines.append(f"{r['policy']:<8} {r['view']:<8} {r['robot']:<8} {r['tasks']:>8} {r['success']:>8.0%} "
                     f"{r['final_distance_cm']:>11.1f} +- {r['final_distance_se_cm']:.1f}")
    return "\n".join(lines)
