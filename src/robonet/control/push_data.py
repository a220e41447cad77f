"""Pushing-rich exploration in the pushing tasks' own scenes: video-model training data that
looks like what the planner will face.

RoboNet's data is random exploration over the whole table, where the arm touches an object
now and then; the pushing tasks start with the tool low beside one object, seen from the
task cameras (elevation >= 40 degrees). Each trajectory here is recorded from such a start
(a :class:`~robonet.control.tasks.push.PushScene` of a data seed, never a benchmark seed), in
segments: the tool heads at the object and on through it, leaves it (straight away or
past it), or goes a random way, and now and then turns to a new heading, always at a
pushing height, the gripper left to autograsp.
The exploration knows where the object is (as a lab's scripted collection would); what is
stored is the ordinary RoboNet trajectory.

The planner's own episodes (:func:`collect_planner_data`) are the other kind: a control
policy run on pushing tasks of their own seed and recorded the same way, so that a model
can be trained on the actions its planner chooses (on-policy data, as in DAgger). The
planner's candidates (:func:`collect_candidate_data`) are a third: sequences its CEM samples
at a task's first decision, each run from the same start.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonet.collect import Autograsp, Observation, Policy, RecordConfig, record
from robonet.control.policies.base import Observation as ControlObservation
from robonet.control.policies.base import Policy as ControlPolicy
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import push_planner
from robonet.control.tasks.push import PushScene, PushTask
from robonet.errors import ConfigError
from robonet.format import write
from robonet.parallel import map_progress, threads_per_worker
from robonet.planning import PlannerConfig

DATA_SEED = 1000  # task seeds of training data; the benchmarks use 0
PLANNER_DATA_SEED = 2000  # task seeds of the planner's own episodes (collect_planner_data)
CANDIDATE_DATA_SEED = 3000  # task seeds of the planner's candidates (collect_candidate_data)
# Bumped whenever the exploration changes, so that a cached collection of another kind is
# not taken for this one (benchmarks/bench_train.py names its data folder with it).
# 4: the files say when the arm hides an object (env/object_visible). 5: objects resist rolling
# and rest where placed, goals are drawn after the approach, grazes aim beside the object's edge.
DATA_VERSION = 5


@dataclass
class PushExploration(Policy):
    """Segments of motion at a pushing height, the gripper left to autograsp. Each segment
    heads at the object and on through it (``push_p``), leaves it (``leave_p``: from straight
    away to past it, within 90 degrees of the heading away from the object), heads past its
    side (``graze_p``: at a point ``graze_offset`` metres beside its edge, so that some
    graze it and some miss it by a little) or goes a random way at a random speed; a new
    segment starts with probability ``switch_p`` per step.

    One heading per trajectory (the first version) taught the model pushes but never the
    tool leaving an object it touched, and the planner's pushes are exactly that: approach,
    contact, back off, go round, push again. The second version added segments but still
    headed at the object 70% of the time, so near the object a moving tool nearly always
    pushed it, and the model learned that an object near a moving tool moves with it:
    in the retreat probe it dragged the object's pixel after the tool (docs/models.md,
    round 5). Leaving segments are the counter-examples, at the height where a planner's
    candidate actions pass the object: with ``push_p=0.5, leave_p=0.25`` the drag was gone,
    but the planner did no better (round 6). The planner then swept the tool past the object
    towards the goal, and the model moved the object along (a phantom push, round 9): heading
    at the object with 0.2 rad of jitter from 8 cm passes within about 2 cm of its centre, so
    the exploration hardly ever passes close beside an object without pushing it squarely.
    Grazing segments are those near misses and glancing contacts. The defaults are version
    2's, the data ``push-base`` was trained on (``leave_p=0, graze_p=0`` make version 2's
    draws exactly: a share of 0 draws nothing)."""

    scene: PushScene | None = None
    push_p: float = 0.7
    leave_p: float = 0.0
    graze_p: float = 0.0
    # From the object's edge (its footprint's radius, up to 6.5 cm for a lying capsule; until
    # data version 5 from the centre, 4-10 cm). The hands are wide (an open panda hand spans
    # about 20 cm), so with single 12-step segments 4-10 cm from the centre moved the object in
    # 40-70% of them, per robot.
    graze_offset: tuple[float, float] = (0.015, 0.075)
    switch_p: float = 0.1
    speed: tuple[float, float] = (0.015, 0.045)  # metres per step of a heading push
    heading_jitter: float = 0.2  # radians
    std: tuple[float, float, float] = (0.025, 0.025, 0.01)  # of the noise on a random way; a push has half
    height: tuple[float, float] = (-0.01, 0.015)  # a push's tool height over the object's centre, metres
    beta: float = 0.6
    adim = 4
    primitives = "autograsp"

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self._height = float(self.scene.robot.commanded_pose[2])
        self._segment()
        self._noise = rng.standard_normal(3)
        self._grasp = Autograsp()

    def _segment(self) -> None:
        rng, robot = self.rng, self.scene.robot
        gap = self.scene.object_position()[:2] - robot.commanded_pose[:2]
        towards = np.arctan2(gap[1], gap[0])
        draw = rng.random()
        leaving = self.push_p <= draw < self.push_p + self.leave_p
        if draw < self.push_p + self.leave_p + self.graze_p:  # a heading at a pushing speed
            if draw < self.push_p:
                angle = towards + rng.normal(0, self.heading_jitter)
            elif leaving:
                angle = towards + np.pi + rng.uniform(-np.pi / 2, np.pi / 2)
            else:  # grazing
                side = rng.choice((-1.0, 1.0)) * (self.scene.object_half_width() + rng.uniform(*self.graze_offset))
                beside = gap + side * np.array([-np.sin(towards), np.cos(towards)])
                angle = np.arctan2(beside[1], beside[0])
            speed = rng.uniform(*self.speed)
            if not leaving:  # at the object: at a height that meets it
                self._height = self.scene.object_position()[2] + rng.uniform(*self.height)
            self._std = np.asarray(self.std) / 2
        else:
            angle, speed = rng.uniform(0, 2 * np.pi), rng.uniform(0, self.speed[1])
            self._std = np.asarray(self.std)
        self._velocity = speed * np.array([np.cos(angle), np.sin(angle)])

    def act(self, obs: Observation) -> np.ndarray:
        if obs.t > 0 and self.rng.random() < self.switch_p:
            self._segment()
        self._noise = self.beta * self._noise + np.sqrt(1 - self.beta**2) * self.rng.standard_normal(3)
        delta = self._noise * self._std
        delta[:2] += self._velocity
        delta[2] += 0.5 * (self._height - self.scene.robot.commanded_pose[2])  # stay at pushing height
        return np.array([*delta, 0.0, self._grasp.gripper(obs)])

    @property
    def policy_desc(self) -> str:
        graze = f"graze_p={self.graze_p:g},graze_offset={list(self.graze_offset)}," if self.graze_p else ""
        return (f"push_exploration(push_p={self.push_p:g},leave_p={self.leave_p:g},{graze}switch_p={self.switch_p:g},"
                f"speed={list(self.speed)},"
                f"heading_jitter={self.heading_jitter:g},std={list(self.std)},height={list(self.height)},"
                f"beta={self.beta:g})+autograsp")


@dataclass
class PlannerRecording(Policy):
    """A pushing task's control policy (a planner that sees the task's frames, e.g. the learned
    one) run as a recording policy, so that its own episodes become training data.

    The learned planner fails on pushes the exploration does not make: it sweeps the tool past
    the object towards the goal, and the model, having learned that an object near a moving
    tool moves with it, promises a push that never happens (docs/models.md, round 9). Only the
    planner makes such sweeps often, so its episodes, labelled by the simulator, are the data
    that can teach the model otherwise (DAgger's on-policy data).

    The first step is the still step every task starts with (:meth:`PushScene.start`), so the
    planner sees what it sees in the benchmark; the gripper follows autograsp, as it executes.

    With ``open_loop`` > 1 the planner (a :class:`~robonet.control.policies.push.PixelPlanner`)
    plans every ``open_loop`` steps and its whole plan's first ``open_loop`` actions run
    unchanged: the sequences it ranked first, as the model promised them, at a fraction of
    the planning an MPC episode costs. A planner fails on the sequences its model is most
    wrongly optimistic about, and those are what this records.
    """

    scene: PushScene | None = None
    planner: ControlPolicy | None = None
    desc: str = ""
    open_loop: int = 1
    adim = 4
    primitives = "autograsp"

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self._frames: list = []
        self._actions: list[np.ndarray] = []
        self._states: list[np.ndarray] = []
        self._pose: np.ndarray | None = None
        self._grasp = Autograsp()
        self._queue: list[np.ndarray] = []

    def act(self, obs: Observation) -> np.ndarray:
        robot = self.scene.robot
        if self._pose is not None:  # the last command as executed: clipped into the bounds
            self._actions.append(np.array([*(robot.commanded_pose - self._pose), robot.gripper_command]))
        self._pose = robot.commanded_pose
        self._frames.append(self.scene.observe())
        self._states.append(obs.state)
        cartesian = np.zeros(4)
        if obs.t > 0:
            if not self._queue:
                seen = ControlObservation(self._frames, self._actions, obs.t, self.scene, self.scene.rng,
                                          self._states)
                if self.open_loop == 1:
                    self._queue = [self.planner.act(seen).action]
                else:
                    self._queue = list(self.planner.act(seen, executed=self.open_loop).plan[: self.open_loop])
            cartesian = np.asarray(self._queue.pop(0), dtype=np.float64)[:4]
        return np.array([*cartesian, self._grasp.gripper(obs)])

    @property
    def policy_desc(self) -> str:
        return self.desc


@dataclass
class SequencePlayback(Policy):
    """One fixed action sequence after the task's still step, the gripper on autograsp: a
    planner's candidate recorded as an ordinary trajectory."""

    sequence: np.ndarray | None = None  # (T, 4)
    desc: str = ""
    adim = 4
    primitives = "autograsp"

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self._grasp = Autograsp()

    def act(self, obs: Observation) -> np.ndarray:
        cartesian = np.zeros(4) if obs.t == 0 else np.asarray(self.sequence[obs.t - 1], np.float64)[:4]
        return np.array([*cartesian, self._grasp.gripper(obs)])

    @property
    def policy_desc(self) -> str:
        return self.desc


@dataclass(frozen=True)
class Exploring:
    """The recipe of :class:`PushExploration` for a scene (plain data, for worker processes)."""

    push_p: float = PushExploration.push_p
    leave_p: float = PushExploration.leave_p
    graze_p: float = PushExploration.graze_p

    def __post_init__(self) -> None:
        shares = {"push_p": self.push_p, "leave_p": self.leave_p, "graze_p": self.graze_p}
        if not all(0 <= p <= 1 for p in shares.values()) or sum(shares.values()) > 1 + 1e-9:
            raise ConfigError("exploration shares must lie in [0, 1] and sum to at most 1 (the rest go a random "
                              "way): " + ", ".join(f"{k}={v:g}" for k, v in shares.items()))

    def build(self, scene: PushScene) -> Policy:
        return PushExploration(scene, push_p=self.push_p, leave_p=self.leave_p, graze_p=self.graze_p)


@dataclass(frozen=True)
class Planning:
    """The recipe of a :class:`PlannerRecording` of the policy ``spec`` builds, with ``threads``
    torch threads in each worker, executing ``open_loop`` planned actions per plan."""

    spec: PushPolicySpec
    threads: int = 1
    open_loop: int = 1

    def __post_init__(self) -> None:
        if self.spec.policy == "random" and self.open_loop > 1:
            raise ConfigError("open-loop recording needs a planner: the random policy makes no plans")
        if not 1 <= self.open_loop <= self.spec.planner.horizon:
            raise ConfigError(f"open_loop must lie in [1, the planner's horizon {self.spec.planner.horizon}], "
                              f"got {self.open_loop}")

    def build(self, scene: PushScene) -> Policy:
        import torch

        torch.set_num_threads(self.threads)
        planner, spec = self.spec.planner, self.spec
        loop = f",open_loop={self.open_loop}" if self.open_loop > 1 else ""
        desc = (f"{spec.policy}_planner(ckpt={Path(spec.ckpt).name if spec.ckpt else None},method={planner.method},"
                f"samples={planner.samples},horizon={planner.horizon},iterations={planner.iterations},"
                f"std={list(planner.std)},seed={planner.seed}{loop})+autograsp")
        return PlannerRecording(scene, spec.build(scene), desc, self.open_loop)


@dataclass(frozen=True)
class _Job:
    task: PushTask
    path: str
    steps: int
    policy: Exploring | Planning


_scenes: dict = {}  # robot -> compiled scene, per worker process


def _scene(task: PushTask) -> PushScene:
    from robonet.sim.robots import robot_spec
    from robonet.sim.scene import build_scene

    if task.robot not in _scenes:
        _scenes[task.robot] = build_scene(robot_spec(task.robot))
    return PushScene(task, scene=_scenes[task.robot])


def _write(task: PushTask, build: Callable[[PushScene], Policy], steps: int, path: str) -> float:
    """Record ``steps`` steps of the policy ``build`` makes for the task's scene, from its start,
    into ``path``; returns how far the object moved (metres), to report touch rates."""
    scene = _scene(task)
    start = scene.object_position()
    try:
        # A stream of its own: the task's chose the camera and the start.
        traj = record(scene.robot, build(scene), task.rng(1), RecordConfig(steps), reset_robot=False)
        write(traj, path)
        return float(np.linalg.norm(scene.object_position()[:2] - start[:2]))
    finally:
        scene.close()


def _record(job: _Job) -> float:
    return _write(job.task, job.policy.build, job.steps, job.path)


def _report(moved: np.ndarray, kind: str) -> None:
    if len(moved):
        print(f"objects moved in {np.mean(moved > 0.01):.0%} of {len(moved)} new {kind} "
              f"(> 1 cm; median {np.median(moved) * 100:.1f} cm)")


def _collect(jobs: list[_Job], workers: int | None, progress: bool, executor: str, desc: str) -> list[str]:
    """Record the jobs whose files are not there yet (a rerun resumes); the same jobs give the
    same files whatever the worker count or executor (``robonet.parallel``)."""
    todo = [job for job in jobs if not os.path.exists(job.path)]
    if todo:
        Path(todo[0].path).parent.mkdir(parents=True, exist_ok=True)
    moved = np.array(list(map_progress(_record, todo, workers=workers, desc=desc, unit="traj",
                                       progress=progress, min_items=2, executor=executor)))
    if progress:
        _report(moved, "trajectories")
    return [job.path for job in jobs]


def collect_push_data(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int, seed: int = DATA_SEED,
                      steps: int = 30, push_p: float = PushExploration.push_p,
                      leave_p: float = PushExploration.leave_p, graze_p: float = PushExploration.graze_p,
                      workers: int | None = None,
                      progress: bool = True, cameras: Sequence[str] = (), executor: str = "local") -> list[str]:
    """Write ``n_per_robot`` pushing trajectories per robot as ``<out_dir>/push_<robot>_traj<i>.hdf5``
    and say how often the object was moved. ``cameras``: named cameras taken in turn instead of
    each task's own (one camera makes the image motion of an action the same in every file).

    Files already there are kept (a rerun resumes); the same arguments give the same files
    whatever the worker count or executor (``robonet.parallel``).
    """
    out, recipe = Path(out_dir), Exploring(push_p, leave_p, graze_p)
    # Starts with the object hidden stay in the data (since version 2):
    # the model should see the arm cover and uncover objects, even if no task starts so.
    jobs = [_Job(PushTask(robot, i, seed, camera=cameras[i % len(cameras)] if cameras else None,
                          visible_start=False),
                 str(out / f"push_{robot}_traj{i:05d}.hdf5"), steps, recipe)
            for robot in robots for i in range(n_per_robot)]
    return _collect(jobs, workers, progress, executor, "push data")


def collect_planner_data(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int, spec: PushPolicySpec,
                         seed: int = PLANNER_DATA_SEED, steps: int = 16, camera: str | None = None,
                         workers: int | None = None, progress: bool = True, executor: str = "local",
                         open_loop: int = 1) -> list[str]:
    """Write ``n_per_robot`` episodes per robot of the pushing policy ``spec`` (e.g. the learned
    planner, ``learned-tracked``) as ``<out_dir>/plan_<robot>_traj<i>.hdf5``: pushing tasks of
    ``seed`` (visible starts, as the benchmark's; goals ``PushTask``'s), recorded as ordinary
    RoboNet trajectories, the planner replanning every ``open_loop`` steps
    (:class:`PlannerRecording`). Resumes as :func:`collect_push_data` does."""
    out = Path(out_dir)
    recipe = Planning(spec, threads_per_worker(workers), open_loop)
    jobs = [_Job(PushTask(robot, i, seed, camera=camera), str(out / f"plan_{robot}_traj{i:05d}.hdf5"), steps,
                 recipe)
            for robot in robots for i in range(n_per_robot)]
    return _collect(jobs, workers, progress, executor, f"{spec.policy} episodes")


@dataclass(frozen=True)
class _CandidateJob:
    task: PushTask
    paths: tuple[str, ...]
    planner: PlannerConfig


def _record_candidates(job: _CandidateJob) -> list[float]:
    """The task's first decision, then each kept candidate from the same start into its file
    (those already there are kept); how far each new one moved the object (metres)."""
    from robonet.control.candidates import first_decision

    todo = [i for i, path in enumerate(job.paths) if not os.path.exists(path)]
    if not todo:
        return []
    scene = _scene(job.task)
    try:
        _, candidates = first_decision(scene, job.planner)
    finally:
        scene.close()
    # Drawn from all the decision's samples, every CEM iteration's: the planner scores them all.
    kept = job.task.rng(2).choice(len(candidates.sequences), size=len(job.paths), replace=False)
    p = job.planner
    # One description for all: training balances kinds of data by it.
    desc = (f"oracle_candidate(method={p.method},samples={p.samples},horizon={p.horizon},"
            f"iterations={p.iterations},std={list(p.std)},seed={p.seed})+autograsp")
    moved = []
    for i in todo:
        k = int(kept[i])
        sequence = candidates.sequences[k]
        moved.append(_write(job.task, lambda _, seq=sequence: SequencePlayback(seq, desc), len(sequence) + 1,
                            job.paths[i]))
    return moved


def candidate_planner() -> PlannerConfig:
    """The benchmark's planner with an 11-step horizon: a candidate's file (the still step,
    then the sequence) holds the 12 frames of a training clip."""
    return push_planner(horizon=11)


def check_candidate_keep(keep: int, planner: PlannerConfig) -> None:
    """A decision samples ``samples`` x ``iterations`` sequences; ``keep`` of them are recorded."""
    if not 1 <= keep <= planner.samples * planner.iterations:
        raise ConfigError(f"keep must lie in [1, {planner.samples * planner.iterations}] (the decision's samples), "
                          f"got {keep}")


def collect_candidate_data(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int, keep: int = 12,
                           planner: PlannerConfig | None = None, seed: int = CANDIDATE_DATA_SEED,
                           camera: str | None = None, workers: int | None = None, progress: bool = True,
                           executor: str = "local") -> list[str]:
    """For ``n_per_robot`` pushing tasks per robot (of ``seed``, visible starts), run the oracle
    planner's first decision (:func:`robonet.control.candidates.first_decision`) and record
    ``keep`` of the sequences its CEM sampled, drawn at random, each from the task's start,
    as ``<out_dir>/cand_<robot>_traj<i>_<k>.hdf5``: the still step, then the sequence. The
    default planner is :func:`candidate_planner`. Resumes as :func:`collect_push_data` does."""
    planner = planner or candidate_planner()
    check_candidate_keep(keep, planner)
    out = Path(out_dir)
    jobs = [_CandidateJob(PushTask(robot, i, seed, camera=camera),
                          tuple(str(out / f"cand_{robot}_traj{i:05d}_{k:03d}.hdf5") for k in range(keep)), planner)
            for robot in robots for i in range(n_per_robot)]
    out.mkdir(parents=True, exist_ok=True)
    moved = np.array([m for ms in map_progress(_record_candidates, jobs, workers=workers, desc="candidates",
                                               unit="start", progress=progress, min_items=2, executor=executor)
                      for m in ms])
    if progress:
        _report(moved, "candidates")
    return [path for job in jobs for path in job.paths]
