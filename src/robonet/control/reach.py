"""Goal-image reaching in the simulated lab: tasks, policies, the inverse-model controller,
and the episode runner shared by all of them.

A task is a seeded scene, a start pose and a goal pose of the end effector. The goal image
is rendered by driving the arm to the goal pose and back (the start state is restored
exactly, objects included), so it shows the gripper at a pose the arm really reaches. An
episode succeeds when the end effector ends within ``radius`` of the goal position.

The reaching lab's scenes are ``"plain"`` by default (:class:`PlainScene`): one fixed
dressing of the table (surfaces, tints, lights) and no distractor objects, in the training
data and the tasks alike; ``"random"`` is the collection's full per-episode randomisation.
With randomised scenes each trajectory is a new scene, so a few hundred trajectories are a
few hundred scenes to find the gripper in; the benchmark's results are for the plain lab.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from robonet.collect.robot import GRIPPER_OPEN
from robonet.models.inverse import InverseModel
from robonet.progress import progress_bar
from robonet.sim import SceneRandomization, SimConfig, SimRobot, collect_dataset
from robonet.sim.randomize import SceneSample, place_objects

SCENES = ("plain", "random")


@dataclass
class PlainScene(SceneRandomization):
    """Every episode dressed alike: the surfaces, tints and lights of the one draw seeded by
    ``look_seed``; ``n_objects`` distractors (none by default) and the cameras drawn as usual."""

    n_objects: tuple[int, int] = (0, 0)
    look_seed: int = 3  # a light grey table under soft light: the black WidowX and the red Sawyer stand out

    def sample(self, rng: np.random.Generator, workspace_low: np.ndarray,
               workspace_high: np.ndarray) -> SceneSample:
        look = SceneRandomization(n_objects=(0, 0)).sample(np.random.default_rng(self.look_seed),
                                                           workspace_low, workspace_high)
        n = int(rng.integers(self.n_objects[0], self.n_objects[1] + 1))
        return replace(look, objects=place_objects(rng, n, workspace_low, workspace_high),
                       cameras=self._cameras(rng))


def scene_randomization(scene: str, cameras: Sequence[str]) -> SceneRandomization:
    """The randomisation of a reaching lab (``"plain"`` or ``"random"``) filmed by ``cameras``."""
    if scene == "plain":
        return PlainScene(cameras=tuple(cameras))
    if scene == "random":
        return SceneRandomization(cameras=tuple(cameras))
    raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")


@dataclass(frozen=True)
class ReachConfig:
    """Episode settings. ``max_step`` caps the xyz move of each step (metres, Euclidean) for
    the oracle and the model alike; ``context_std`` is the spread of the small random
    actions of the ``context_steps`` that open every model episode; ``random_std`` that of
    the random-action baseline (the exploration policy's xy and z spreads)."""

    steps: int = 15
    radius: float = 0.05
    min_distance: float = 0.08
    max_step: float = 0.05
    context_steps: int = 2
    context_std: float = 0.01
    random_std: tuple[float, float, float] = (0.035, 0.035, 0.08)
    image_size: tuple[int, int] = (48, 64)
    scene: str = "plain"


@dataclass(frozen=True)
class ReachTask:
    """Reach from a seeded start to a seeded goal with ``robot`` seen from named camera ``camera``."""

    robot: str
    camera: str
    seed: int


@dataclass
class Observation:
    """What a policy may use at one step: the frames so far (the latest is the current one),
    the actions executed between them, the goal image, and (for the oracle) the true poses."""

    frames: list[np.ndarray]
    actions: list[np.ndarray]
    goal_image: np.ndarray
    pose: np.ndarray
    goal_pose: np.ndarray
    rng: np.random.Generator


@dataclass
class Episode:
    task: ReachTask
    policy: str
    final_distance: float
    success: bool
    start_distance: float
    frames: list[np.ndarray] = field(repr=False)
    goal_image: np.ndarray = field(repr=False)


class Policy(ABC):
    """Maps an observation to a 5-D action ``[dx, dy, dz, dyaw, gripper]``."""

    name: str

    @abstractmethod
    def act(self, obs: Observation) -> np.ndarray:
        """The command for this step."""


def _cap(delta: np.ndarray, max_step: float) -> np.ndarray:
    norm = float(np.linalg.norm(delta))
    return delta if norm <= max_step else delta * (max_step / norm)


def _action(xyz: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    return np.array([*xyz, yaw, GRIPPER_OPEN])


class RandomPolicy(Policy):
    """Gaussian xyz deltas with the exploration policy's spreads: the floor to beat."""

    name = "random"

    def __init__(self, config: ReachConfig):
        self.std = np.asarray(config.random_std)

    def act(self, obs: Observation) -> np.ndarray:
        return _action(obs.rng.normal(0.0, self.std))


class OraclePolicy(Policy):
    """A scripted straight line to the goal from the true pose, ``max_step`` per step: the ceiling."""

    name = "oracle"

    def __init__(self, config: ReachConfig):
        self.max_step = config.max_step

    def act(self, obs: Observation) -> np.ndarray:
        return _action(_cap(obs.goal_pose[:3] - obs.pose[:3], self.max_step))


class InverseController(Policy):
    """The closed-loop controller: ``context_steps`` small random actions, then each step the
    model's predicted displacement to the goal, capped at ``max_step`` (and the yaw change
    at the data's per-step spread), given the last context (frame, action) pairs."""

    name = "model"

    def __init__(self, model: InverseModel, config: ReachConfig):
        self.model, self.config = model.eval(), config
        self.context = model.config.context_frames
        if config.context_steps < self.context:
            raise ValueError(f"the model needs {self.context} context steps, the config gives {config.context_steps}")

    def act(self, obs: Observation) -> np.ndarray:
        cfg = self.config
        if len(obs.actions) < cfg.context_steps:
            return _action(obs.rng.normal(0.0, cfg.context_std, 3))
        n = self.context

        def tensor(images: Sequence[np.ndarray]) -> torch.Tensor:
            return torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).float().div_(255)

        frames = tensor(obs.frames[-n - 1 : -1])[None]
        actions = torch.from_numpy(np.stack(obs.actions[-n:])[:, : self.model.config.action_dim]).float()[None]
        delta = self.model.act(frames, actions, tensor(obs.frames[-1:]), tensor([obs.goal_image]))[0].numpy()
        yaw = float(np.clip(delta[3], -self.model.action_scale[3], self.model.action_scale[3])) \
            if delta.shape[0] > 3 else 0.0
        return _action(_cap(delta[:3], cfg.max_step), yaw)


class Lab:
    """The simulated robots of a benchmark, one per (robot, camera), built on first use."""

    def __init__(self, config: ReachConfig):
        self.config = config
        self._robots: dict[tuple[str, str], SimRobot] = {}

    def robot(self, task: ReachTask) -> SimRobot:
        key = (task.robot, task.camera)
        if key not in self._robots:
            randomization = scene_randomization(self.config.scene, (task.camera,))
            self._robots[key] = SimRobot(SimConfig(robot=task.robot, image_size=self.config.image_size,
                                                   randomization=randomization))
        return self._robots[key]

    def close(self) -> None:
        for sim in self._robots.values():
            sim.close()


def _goal(rng: np.random.Generator, sim: SimRobot, start: np.ndarray, min_distance: float) -> np.ndarray:
    """A goal position in the part of the workspace that resets use, ``min_distance`` or more away."""
    low, high = sim.bounds.low[:3], sim.bounds.high[:3]
    span = high - low
    for _ in range(1000):
        goal = low + span * rng.uniform([0.2, 0.2, 0.4], [0.8, 0.8, 0.9])
        if np.linalg.norm(goal - start[:3]) >= min_distance:
            return goal
    raise ValueError(f"no goal {min_distance} m away from {start[:3]} in the workspace of {sim.config.robot}")


def prepare(sim: SimRobot, task: ReachTask, config: ReachConfig) -> tuple[np.ndarray, np.ndarray, np.random.Generator]:
    """Reset ``sim`` to the task's start; return the reached goal pose, its image and the
    episode's random stream (every policy sees the same task and the same stream)."""
    rng = np.random.default_rng([task.seed, 7])
    sim.reset(rng)
    start_state, start = sim.get_state(), sim.tool_pose()
    goal = _goal(rng, sim, start, config.min_distance)
    for _ in range(40):  # drive there the way a policy would, at twice the step cap
        delta = goal - sim.commanded_pose[:3]
        if np.linalg.norm(delta) < 1e-4:
            break
        sim.step(_action(_cap(delta, 2 * config.max_step)))
    for _ in range(3):  # settle: the goal image shows the arm at rest
        sim.step(_action(np.zeros(3)))
    goal_pose, goal_image = sim.tool_pose(), sim.images()[0]
    sim.set_state(start_state)
    return goal_pose, goal_image, rng


def run_episode(sim: SimRobot, task: ReachTask, policy: Policy, config: ReachConfig) -> Episode:
    """One closed-loop episode of ``config.steps`` actions."""
    goal_pose, goal_image, rng = prepare(sim, task, config)
    obs = Observation(frames=[sim.images()[0]], actions=[], goal_image=goal_image, pose=sim.tool_pose(),
                      goal_pose=goal_pose, rng=rng)
    start_distance = float(np.linalg.norm(obs.pose[:3] - goal_pose[:3]))
    for _ in range(config.steps):
        applied = sim.step(policy.act(obs))
        obs.actions.append(applied[:4])
        obs.frames.append(sim.images()[0])
        obs.pose = sim.tool_pose()
    distance = float(np.linalg.norm(obs.pose[:3] - goal_pose[:3]))
    return Episode(task, policy.name, distance, distance <= config.radius, start_distance, obs.frames, goal_image)


def run_episodes(lab: Lab, tasks: Sequence[ReachTask], policy: Policy, progress: bool = True,
                 desc: str | None = None) -> list[Episode]:
    return [run_episode(lab.robot(task), task, policy, lab.config)
            for task in progress_bar(tasks, desc=desc or policy.name, unit="episode", disable=not progress)]


def summarise(episodes: Sequence[Episode]) -> dict[str, float]:
    """Success rate and final distance (mean and standard error) of some episodes."""
    distances = np.array([e.final_distance for e in episodes])
    n = len(distances)
    return {"episodes": n, "success": float(np.mean([e.success for e in episodes])),
            "distance_mean": float(distances.mean()),
            "distance_se": float(distances.std(ddof=1) / np.sqrt(n)) if n > 1 else 0.0}


def episode_video(episode: Episode) -> np.ndarray:
    """(T, H, 2W + 2, 3) uint8: the current frame beside the goal image, step by step."""
    from robonet.media import grid_video

    frames = np.stack(episode.frames)
    goal = np.broadcast_to(episode.goal_image, frames.shape)
    return grid_video([[frames, np.ascontiguousarray(goal)]])


def collect_training_data(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int,
                          cameras: Sequence[str], seed: int = 0, workers: int = 1, steps: int = 30,
                          image_size: tuple[int, int] = (48, 64), scene: str = "plain",
                          progress: bool = True) -> list[str]:
    """Exploration trajectories filmed by every one of ``cameras`` (named viewpoints), so that
    a viewpoint left out of them is one the model never saw, in ``scene`` (see
    :func:`scene_randomization`). Files already there are kept."""
    return collect_dataset(out_dir, robots, n_per_robot, seed=seed, workers=workers, image_size=image_size,
                           steps=steps, progress=progress, randomization=scene_randomization(scene, cameras))


# The views of the benchmark: five named cameras spread over the front of the table to
# train on, and one between them (azimuth 16 degrees, nearer and wider than its neighbours)
# that training never sees.
TRAIN_CAMERAS = ("sim081", "sim008", "sim103", "sim013", "sim060")
HELDOUT_CAMERA = "sim050"


def make_tasks(robots: Sequence[str], n: int, cameras: Sequence[str], seed: int = 0) -> list[ReachTask]:
    """``n`` seeded tasks per robot, cycling over ``cameras``."""
    return [ReachTask(robot, cameras[i % len(cameras)], seed * 100_000 + r * 1000 + i)
            for r, robot in enumerate(robots) for i in range(n)]


def evaluate_reaching(model: InverseModel | None, robots: Sequence[str], n_tasks: int = 10,
                      seen_cameras: Sequence[str] = TRAIN_CAMERAS, heldout_camera: str = HELDOUT_CAMERA,
                      config: ReachConfig | None = None, seed: int = 0, gif_dir: str | os.PathLike | None = None,
                      gifs_per_row: int = 2, progress: bool = True) -> list[dict]:
    """Random and oracle rows on the seen-view tasks, and with a model, its rows on the seen
    views and on the held-out one (the same start and goal poses, scenes and seeds). One
    dict per (policy, view, robot) and per (policy, view) over all robots."""
    from robonet.media import save_gif

    config = config or ReachConfig()
    seen = make_tasks(robots, n_tasks, seen_cameras, seed)
    held = [replace(task, camera=heldout_camera) for task in seen]
    runs: list[tuple[Policy, str, list[ReachTask]]] = [(RandomPolicy(config), "seen", seen),
                                                       (OraclePolicy(config), "seen", seen)]
    if model is not None:
        controller = InverseController(model, config)
        runs += [(controller, "seen", seen), (controller, "heldout", held)]
    lab = Lab(config)
    rows = []
    try:
        for policy, view, tasks in runs:
            episodes = run_episodes(lab, tasks, policy, progress, desc=f"{policy.name} ({view} view)")
            for robot in [*robots, "all"]:
                mine = [e for e in episodes if robot in ("all", e.task.robot)]
                rows.append({"policy": policy.name, "view": view, "robot": robot, **summarise(mine)})
            if gif_dir is not None:
                os.makedirs(gif_dir, exist_ok=True)
                for robot in robots:
                    for e in [e for e in episodes if e.task.robot == robot][:gifs_per_row]:
                        save_gif(episode_video(e), os.path.join(
                            gif_dir, f"{policy.name}_{view}_{robot}_task{e.task.seed}.gif"))
    finally:
        lab.close()
    return rows


def format_rows(rows: Sequence[dict]) -> str:
    """The rows as a fixed-width table: success rate and final distance (mean +- s.e.)."""
    lines = [f"{'policy':<8} {'view':<8} {'robot':<8} {'episodes':>8} {'success':>8} {'final distance (m)':>20}"]
    for r in rows:
        lines.append(f"{r['policy']:<8} {r['view']:<8} {r['robot']:<8} {r['episodes']:>8} {r['success']:>8.0%} "
                     f"{r['distance_mean']:>11.3f} +- {r['distance_se']:.3f}")
    return "\n".join(lines)
