"""Runs an experiment's cells piece by piece, every piece cached on disk under one root.

Layout (names carry a digest of the spec they hold, so a changed budget or count is a new
piece, never a stale one reused):

- ``pools/<cameras>-seed<k>/``: exploration trajectories (``pools/push-<camera>-step<m>-seed<k>/``:
  pushing starts), collected per robot up to the largest count any cell asks for (a larger
  count later extends the pool);
- ``data/<digest>/``: one cell's selection, hard links into its pool, with its catalog and
  frame cache (reaching);
- ``runs/<name>-<digest>-seed<k>/``: a training run; interrupted, it resumes from its last
  checkpoint; ``done.json`` marks it complete;
- ``evals/<run>-<evaluation>.json`` and ``baselines/<policy>-<evaluation>.json``: episode
  results.

Re-running a finished cell reads these and computes nothing.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from robonet.atomic import atomic_path
from robonet.errors import RoboNetError
from robonet.experiments.spec import Data, Evaluation, Experiment, Training, digest
from robonet.parallel import map_progress, threads_per_worker


def _write_json(path: Path, value: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, ".json") as tmp:
        Path(tmp).write_text(json.dumps(value, indent=1) + "\n")


def read_json(path: Path) -> dict | None:
    """A result the runner wrote, or None where it has not been written yet."""
    return json.loads(path.read_text()) if path.exists() else None


@dataclass(frozen=True)
class Workspace:
    """Where an experiment suite keeps its pieces."""

    root: Path

    def pool(self, data: Data) -> Path:
        return self.root / "pools" / _KINDS[data.task].pool_name(data)

    def data(self, data: Data) -> Path:
        return self.root / "data" / f"{'+'.join(data.robots)}-{data.per_robot}-{digest(data)}"

    def run(self, training: Training, seed: int) -> Path:
        return self.root / "runs" / f"{training.name}-{digest(training)}-seed{seed}"

    def done(self, training: Training, seed: int) -> dict | None:
        return read_json(self.run(training, seed) / "done.json")

    def evaluation(self, training: Training, seed: int, evaluation: Evaluation) -> Path:
        return self.root / "evals" / f"{self.run(training, seed).name}-{evaluation.view}-{digest(evaluation)}.json"

    def baseline(self, policy: str, evaluation: Evaluation) -> Path:
        return self.root / "baselines" / f"{policy}-{evaluation.robot}-{evaluation.view}-{digest(evaluation)}.json"


# --- data ---------------------------------------------------------------------------------

def prepare_data(ws: Workspace, selections: Iterable[Data], workers: int, progress: bool = True) -> None:
    """Collect what the pools lack, then link each selection (and catalogue and cache the
    reaching ones: the object model reads its sample files as they are)."""
    selections = sorted(set(selections), key=digest)
    wanted: dict[tuple[Path, str], tuple[Data, set[int]]] = {}
    for data in selections:
        for source, indices in _KINDS[data.task].sources(data):
            for robot in data.robots:
                key = (ws.pool(source), robot)
                wanted.setdefault(key, (source, set()))[1].update(indices)  # a pool's sources differ only in count
    for (pool, robot), (source, indices) in sorted(wanted.items(), key=lambda item: item[0]):
        _KINDS[source.task].collect(pool, source, robot, sorted(indices), workers, progress)
    for data in selections:
        target = ws.data(data)
        if (target / "ready.json").exists():
            continue
        target.mkdir(parents=True, exist_ok=True)
        kind = _KINDS[data.task]
        for source, indices in kind.sources(data):
            for robot in data.robots:
                for i in indices:
                    name = kind.file(robot, i)
                    if not (target / name).exists():
                        os.link(ws.pool(source) / name, target / name)
        kind.selected(target, workers, progress)
        _write_json(target / "ready.json", {"trajectories": len(data.robots) * data.per_robot})


# --- training -----------------------------------------------------------------------------

@dataclass(frozen=True)
class _TrainJob:
    training: Training
    seed: int
    data: str
    out: str
    init: str | None
    threads: int


def _train(job: _TrainJob) -> dict:
    import torch

    from robonet.train import checkpoint

    torch.set_num_threads(job.threads)
    t = job.training
    path = _KINDS[t.data.task].train(job)
    # The checkpoint counts training seconds across every process that resumed it.
    seconds = float(checkpoint.load(path)["extra"]["seconds"])
    done = {"checkpoint": path.name, "steps": t.steps, "seconds": seconds, "threads": job.threads,
            "resumed": (Path(job.out) / "resumed").exists()}
    _write_json(Path(job.out) / "done.json", done)
    return done


def train_runs(ws: Workspace, runs: Iterable[tuple[Training, int]], workers: int, progress: bool = True) -> None:
    """Train every (run, seed) not yet done, those whose start is done first, ``workers`` at once."""
    todo = {(t, s) for training, s in runs for t in training.runs()}
    threads = threads_per_worker(workers)
    while todo := {(t, s) for t, s in todo if ws.done(t, s) is None}:
        ready = sorted(((t, s) for t, s in todo if t.init is None or ws.done(t.init, s) is not None),
                       key=lambda r: (r[0].name, r[1]))
        if not ready:
            raise RoboNetError(f"{ws.root}: training runs wait on starts that cannot run: "
                               f"{', '.join(sorted(t.name for t, _ in todo))}")
        for t, s in ready:
            if ws.run(t, s).exists() and not ws.done(t, s):
                (ws.run(t, s) / "resumed").touch()  # a later run continues an interrupted one
        jobs = [_TrainJob(t, s, str(ws.data(t.data)), str(ws.run(t, s)),
                          str(ws.run(t.init, s) / ws.done(t.init, s)["checkpoint"]) if t.init else None, threads)
                for t, s in ready]
        list(map_progress(_train, jobs, workers=workers, desc="train", unit="run", progress=progress, min_items=2))


# --- evaluation ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _EvalJob:
    evaluation: Evaluation
    policy: str  # "model", "random" or "oracle"
    checkpoint: str | None
    out: str


def _evaluate(job: _EvalJob) -> None:
    import torch

    torch.set_num_threads(1)
    episodes = _KINDS[job.evaluation.task].episodes(job)
    _write_json(Path(job.out), {"evaluation": job.evaluation.__dict__, "policy": job.policy,
                                "checkpoint": job.checkpoint, "episodes": [r.to_dict() for r in episodes]})


def evaluate(ws: Workspace, experiments: Sequence[Experiment], seeds: Sequence[int] | None, workers: int,
             progress: bool = True) -> None:
    """Every cell's model on its evaluations, and the random and oracle rows of each evaluation."""
    jobs: dict[str, _EvalJob] = {}
    for exp in experiments:
        for cell in exp.cells:
            for e in cell.evaluations:
                for policy in ("random", "oracle"):
                    path = ws.baseline(policy, e.baseline)
                    jobs[str(path)] = _EvalJob(e.baseline, policy, None, str(path))
                for s in seeds if seeds is not None else exp.seeds:
                    path = ws.evaluation(cell.training, s, e)
                    ckpt = ws.run(cell.training, s) / ws.done(cell.training, s)["checkpoint"]
                    jobs[str(path)] = _EvalJob(e, "model", str(ckpt), str(path))
    todo = [j for j in jobs.values() if not Path(j.out).exists()]
    list(map_progress(_evaluate, todo, workers=workers, desc="evaluate", unit="cell", progress=progress,
                      min_items=2))


def run_experiments(ws: Workspace, experiments: Sequence[Experiment], seeds: Sequence[int] | None = None,
                    workers: int = 2, progress: bool = True) -> None:
    """Everything the experiments need that is not on disk yet: data, training, evaluation."""
    def seeds_of(exp: Experiment) -> Sequence[int]:
        return exp.seeds if seeds is None else seeds

    prepare_data(ws, [t.data for e in experiments for c in e.cells for t in c.training.runs()], workers, progress)
    train_runs(ws, [(c.training, s) for e in experiments for c in e.cells for s in seeds_of(e)], workers, progress)
    evaluate(ws, experiments, seeds, workers, progress)


# --- the two tasks ------------------------------------------------------------------------
# Everything the runner does differently for reaching and for pushing, one class per task:
# the rest of the runner (caching, linking, ordering, resuming) is the same for both.

class _Reach:
    """Exploration trajectories in the reaching lab, the inverse model, reaching episodes."""

    @staticmethod
    def pool_name(data: Data) -> str:
        return f"{'+'.join(data.cameras)}-seed{data.seed}"

    @staticmethod
    def sources(data: Data) -> list[tuple[Data, range]]:
        """Which pool holds which samples: one, every camera filming every trajectory."""
        return [(data, range(data.per_robot))]

    @staticmethod
    def file(robot: str, index: int) -> str:
        from robonet.sim.collection import trajectory_file

        return trajectory_file(robot, index)

    @staticmethod
    def collect(pool: Path, data: Data, robot: str, indices: list[int], workers: int, progress: bool) -> None:
        """Trajectories are collected in order, so the first ``max(indices) + 1``."""
        from robonet.control.reach_data import collect_training_data

        collect_training_data(pool, [robot], max(indices) + 1, data.cameras, seed=data.seed, workers=workers,
                              progress=progress)

    @staticmethod
    def selected(target: Path, workers: int, progress: bool) -> None:
        """A selection's catalog and frame cache, which the inverse model trains from."""
        from robonet.catalog import Catalog
        from robonet.data import FrameCache

        FrameCache.build(Catalog.build(target, workers=workers, progress=progress), (48, 64), workers=workers,
                         progress=progress)

    @staticmethod
    def train(job: _TrainJob) -> Path:
        from robonet.train import TrainConfig, train

        t = job.training
        cfg = TrainConfig(data=job.data, out=job.out, model="inverse", steps=t.steps, batch_size=t.batch_size,
                          lr=t.lr, val_every=1000, checkpoint_every=500, gif_every=10**9, cache=True, seed=job.seed)
        return train(cfg, init_from=job.init, resume=True)

    @staticmethod
    def episodes(job: _EvalJob) -> list:
        from robonet.control.policies.reach import InverseController, RandomReacher, StraightReacher
        from robonet.control.reach_benchmark import run_reach_episodes
        from robonet.control.tasks.reach import ReachConfig, make_tasks
        from robonet.models.loading import load_model
        from robonet.sim.env import RobotCache

        e, config = job.evaluation, ReachConfig()
        if job.policy == "model":
            policy = InverseController(load_model(job.checkpoint)[0], config)
        else:
            policy = RandomReacher(config) if job.policy == "random" else StraightReacher(config)
        cache = RobotCache()
        try:
            return run_reach_episodes(cache, make_tasks([e.robot], e.tasks, e.cameras, e.seed), policy, config,
                                      progress=False)
        finally:
            cache.close()


class _Push:
    """Pushing starts labelled by the simulator, the object model, the pushing benchmark's episodes."""

    @staticmethod
    def pool_name(data: Data) -> str:
        return f"push-{data.cameras[0]}-step{data.step:g}-seed{data.seed}"

    @staticmethod
    def sources(data: Data) -> list[tuple[Data, range]]:
        """One pool per camera: start i comes from that of camera i mod len(cameras)."""
        k = len(data.cameras)
        return [(replace(data, cameras=(camera,)), range(j, data.per_robot, k))
                for j, camera in enumerate(data.cameras)]

    @staticmethod
    def file(robot: str, index: int) -> str:
        from robonet.data.object_samples import start_file

        return start_file(robot, index)

    @staticmethod
    def collect(pool: Path, data: Data, robot: str, indices: list[int], workers: int, progress: bool) -> None:
        from robonet.control.motion_data import collect_motion_samples
        from robonet.control.push_config import push_planner

        collect_motion_samples(pool, [robot], indices, push_planner(step=data.step), seed=data.seed,
                               camera=data.cameras[0], workers=workers, progress=progress)

    @staticmethod
    def selected(target: Path, workers: int, progress: bool) -> None:
        """Nothing: the object model reads its sample files as they are."""

    @staticmethod
    def train(job: _TrainJob) -> Path:
        from robonet.data.object_samples import load_folders
        from robonet.models.configs import ObjectMotionConfig
        from robonet.train.checkpoint import LAST
        from robonet.train.object_motion import ObjectTrainConfig, train_object_model

        t = job.training
        train = ObjectTrainConfig(steps=t.steps, batch_size=t.batch_size, seed=job.seed,
                                  **({} if t.lr is None else {"lr": t.lr}))
        config = ObjectMotionConfig(planner_step=t.data.step, step_bound=t.step_bound)
        train_object_model(load_folders([job.data]), job.out, config, train, init_from=job.init, progress=False)
        return Path(job.out) / LAST

    @staticmethod
    def episodes(job: _EvalJob) -> list:
        """The learned planner plans with the object model at the step it records, the oracle at
        the benchmark's; both pay the evaluation's cost, and random actions none."""
        from robonet.control.learned import planner_step
        from robonet.control.policies.push import PushPolicySpec
        from robonet.control.push_benchmark import push_episode
        from robonet.control.push_config import push_planner
        from robonet.control.tasks.push import push_tasks

        e = job.evaluation
        cost = {} if job.policy == "random" else {"push_weight": e.push_weight,
                                                  "push_path_weight": e.push_path_weight}
        spec = PushPolicySpec("learned" if job.policy == "model" else job.policy,
                              push_planner(step=planner_step(job.checkpoint, None)), job.checkpoint, **cost)
        return [push_episode(task, spec) for task in push_tasks([e.robot], e.tasks, e.seed, e.cameras)]


_KINDS = {"reach": _Reach, "push": _Push}  # by spec.TASKS
