"""The pushing benchmark (``robonet bench push``): random, oracle-planner and learned-planner
pushing on seeded tasks.

Scored from simulator ground truth: the object's final distance to its goal (cm, mean and
standard error) and success (within the task's radius at the end).
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

from robonet.atomic import atomic_path
from robonet.control.episode import EpisodeResult, run_episode, summarize
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import ControlBenchConfig
from robonet.control.tasks.push import PushScene, PushTask
from robonet.parallel import map_progress, threads_per_worker


def push_episode(task: PushTask, spec: PushPolicySpec, steps: int = 15, image_size: tuple[int, int] = (96, 128),
                 plan_size: tuple[int, int] = (48, 64), gif: str | os.PathLike | None = None) -> EpisodeResult:
    """One episode of the policy ``spec`` builds, on the task's own scene (closed after it)."""
    scene = PushScene(task, image_size, plan_size)
    try:
        return run_episode(scene, spec.build(scene), steps, gif)
    finally:
        scene.close()


@dataclass(frozen=True)
class _Job:
    task: PushTask
    spec: PushPolicySpec
    steps: int
    gif: str
    threads: int


def _run_job(job: _Job) -> EpisodeResult:
    import torch

    torch.set_num_threads(job.threads)
    return push_episode(job.task, job.spec, job.steps, gif=job.gif)


def run_control_benchmark(cfg: ControlBenchConfig, progress: bool = True) -> dict:
    """Run every policy on every task; write per-task GIFs and ``control.json`` into ``cfg.out``."""
    specs = cfg.specs()  # a bad policy or a missing checkpoint fails here, before any output
    out = Path(cfg.out)
    (out / "gifs").mkdir(parents=True, exist_ok=True)
    threads = threads_per_worker(cfg.workers)
    results: dict[str, list[EpisodeResult]] = {}
    for spec in specs:
        jobs = [_Job(task, spec, cfg.steps, str(out / "gifs" / f"{spec.policy}_{task.name}.gif"), threads)
                for task in cfg.tasks()]
        results[spec.policy] = list(map_progress(_run_job, jobs, workers=cfg.workers, desc=spec.policy,
                                                 unit="task", progress=progress, min_items=2))
    report = build_report(cfg, results)
    with atomic_path(out / "control.json", ".json") as tmp:
        Path(tmp).write_text(json.dumps(report, indent=2))
    return report


def build_report(cfg: ControlBenchConfig, results: dict[str, list[EpisodeResult]]) -> dict:
    """The benchmark's report of every policy's episodes: overall, per robot, and each episode."""
    return {
        "config": dataclasses.asdict(cfg),
        "policies": {p: summarize(r) for p, r in results.items()},
        "per_robot": {p: {robot: summarize([x for x in r if x.robot == robot]) for robot in cfg.robots}
                      for p, r in results.items()},
        "episodes": {p: [x.to_dict() for x in r] for p, r in results.items()},
    }


def episodes_of(report: dict, policy: str) -> list[EpisodeResult]:
    """A report's episodes of ``policy``, as results again."""
    return [EpisodeResult(**e) for e in report["episodes"][policy]]


def format_report(report: dict) -> str:
    """The benchmark's table: one row per policy, then per policy and robot."""
    lines = [f"{'policy':<10} {'robot':<8} {'tasks':>5} {'success':>8} {'final cm':>14} {'replan s':>9}"]

    def row(policy: str, robot: str, s: dict) -> str:
        return (f"{policy:<10} {robot:<8} {s['tasks']:>5} {s['success']:>8.0%} "
                f"{s['final_distance_cm']:>7.1f} ± {s['final_distance_se_cm']:<4.1f} {s['replan_seconds']:>9.2f}")

    for policy, s in report["policies"].items():
        lines.append(row(policy, "all", s))
    for policy, robots in report["per_robot"].items():
        for robot, s in robots.items():
            lines.append(row(policy, robot, s))
    return "\n".join(lines)
