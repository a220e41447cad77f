"""The object model's training data, from the simulator without rendering a video: for
every sequence a planner sampled, the commanded footprints and where the object really went.

Two sources. At a pushing start, the oracle planner's first decision: one rendered frame and
the decision's 180 rollouts of physics (about 10 s of one core here), where recording the same
samples as video clips costs seconds each (:func:`robonet.control.push_data.collect_candidate_data`);
sweeps, near misses and pushes around the object. And along a learned planner's own
episodes, each decision's last CEM iteration labelled by the simulator: the states the
model's planner reaches (the tool beside the object, the object already moved) and the
sequences it believes best, which a model trained only on first decisions never saw.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from robonet.control.candidates import Recording, first_decision
from robonet.control.episode import run_episode
from robonet.control.footprints import CommandedFootprints
from robonet.control.learned import checkpoint_list, load_predictor
from robonet.control.oracle import SimOracle
from robonet.control.policies.base import Choice, Observation, Policy
from robonet.control.policies.push import PixelPlanner, PushPolicySpec
from robonet.control.push_config import LEARNED, MOTION_DATA_SEED, push_planner
from robonet.control.tasks.push import PushScene, PushTask
from robonet.data.object_samples import PATTERN, MotionSamples, load_files, start_file
from robonet.errors import ConfigError
from robonet.folder_settings import check_folder_settings
from robonet.models.configs import ObjectMotionConfig
from robonet.models.object_motion import object_glimpse
from robonet.parallel import map_progress, threads_per_worker
from robonet.planning import PlannerConfig


def thrown(track: np.ndarray, plan_size: tuple[int, int]) -> np.ndarray:
    """Which of the tracks (N, T, 2) leave the planning frame (``plan_size``, pixels) or are not
    finite: a sweep that threw the object out of view, where its pixel has no answer."""
    h, w = plan_size  # a NaN compares False, so it is outside
    inside = (track[..., 0] >= 0) & (track[..., 0] <= h - 1) & (track[..., 1] >= 0) & (track[..., 1] <= w - 1)
    return ~inside.all(axis=1)


def _samples(scene: PushScene, obs: Observation, sequences: np.ndarray, track: np.ndarray, group: int,
             glimpse: int) -> MotionSamples:
    """``sequences`` (N, T, A) tried from ``scene``'s state now and ``track`` (N, T, 2) where the
    simulator took the object under each, as samples of ``group``. A sequence that threw the
    object out of the frame (:func:`thrown`) is left out with a warning naming the task: its
    pixel has no answer, and one such sample stops a training run (with the robotiq gripper as
    robosuite's file has it, kuka's and ur5e's low sweeps flung the object in about a tenth of
    their sampled sequences, to thousands of pixels or NaN)."""
    out = thrown(track, scene.plan_size)
    if out.any():
        warnings.warn(f"{scene.task.name}: {int(out.sum())} of {len(track)} sampled sequences threw the object out "
                      "of the frame; left out of the samples", stacklevel=2)
        sequences, track = sequences[~out], track[~out]
    n = len(sequences)
    footprints = CommandedFootprints(scene, 1)(obs.actions, sequences).numpy()
    start = scene.object_pixel()[:1].astype(np.float32)
    frame = obs.frames[-1][None].float()
    crop = object_glimpse(frame, torch.from_numpy(start), glimpse).mul(255).round().byte().numpy()
    return MotionSamples(np.repeat(start, n, 0), footprints, np.repeat(crop, n, 0), track.astype(np.float32),
                         np.full(n, group, np.int64))


def start_samples(scene: PushScene, planner: PlannerConfig, group: int, glimpse: int) -> MotionSamples:
    """Every sequence of ``scene``'s first oracle decision as object-model samples of ``group``."""
    obs, candidates = first_decision(scene, planner)
    return _samples(scene, obs, candidates.sequences, candidates.pixels[:, :, 0], group, glimpse)


class LabellingPlanner(Policy):
    """A learned planner whose every decision also yields samples: the sequences its last CEM
    iteration sampled (those around what its model believes best, where a model's errors are
    chosen), each rolled out in the simulator from the state the planner saw."""

    def __init__(self, policy: PixelPlanner, scene: PushScene, group: int, glimpse: int):
        self.policy, self.scene, self.group, self.glimpse = policy, scene, group, glimpse
        self.name = policy.name
        self.recording = Recording(policy.mpc.model)
        policy.mpc.model = self.recording
        self.oracle = SimOracle(scene.robot, [scene.body], scene.matrix, scene.plan_size)
        self.samples: list[MotionSamples] = []

    def act(self, obs: Observation) -> Choice:
        self.recording.sequences.clear()
        self.recording.outputs.clear()
        choice = self.policy.act(obs)
        sequences = self.recording.sequences[-2]  # the last call rolls out the chosen plan
        truth = self.oracle.predict(None, None, torch.from_numpy(sequences)).pixels[:, :, 0]
        self.samples.append(_samples(self.scene, obs, sequences, truth, self.group, self.glimpse))
        return choice


def episode_samples(scene: PushScene, spec: PushPolicySpec, steps: int, group: int, glimpse: int) -> MotionSamples:
    """One episode of the learned planner ``spec`` on ``scene``, labelled at every decision
    (:class:`LabellingPlanner`), as samples of ``group``."""
    policy = LabellingPlanner(spec.build(scene), scene, group, glimpse)
    run_episode(scene, policy, steps)
    return MotionSamples.concat(policy.samples)


@dataclass(frozen=True)
class _Job:
    task: PushTask
    path: str
    group: int
    planner: PlannerConfig
    glimpse: int
    threads: int
    policy: PushPolicySpec | None = None  # on the learned planner's episodes; None: the oracle's first decision
    steps: int = 0


def _collect(job: _Job) -> str:
    if not os.path.exists(job.path):
        torch.set_num_threads(job.threads)
        scene = PushScene(job.task)
        try:
            if job.policy is None:
                samples = start_samples(scene, job.planner, job.group, job.glimpse)
            else:
                samples = episode_samples(scene, job.policy, job.steps, job.group, job.glimpse)
            samples.save(job.path)
        finally:
            scene.close()
    return job.path


MANIFEST = "collection.json"


def _settings(planner: PlannerConfig, seed: int, camera: str | None, glimpse: int, spec: PushPolicySpec | None,
              steps: int) -> dict:
    """What decides a start's samples besides its robot and index: a folder resumed with other
    settings would mix two collections. Checkpoints are named by their bytes, not their paths."""
    labelled = None if spec is None else {
        "policy": spec.policy, "steps": steps, "push_weight": spec.push_weight,
        "push_path_weight": spec.push_path_weight,
        "checkpoints": [hashlib.sha256(Path(name).read_bytes()).hexdigest() for name in checkpoint_list(spec.ckpt)]}
    return {"planner": json.loads(json.dumps(dataclasses.asdict(planner))), "seed": seed, "camera": camera,
            "glimpse": glimpse, "episodes": labelled}


def collect_motion_samples(out_dir: str | os.PathLike, robots: Sequence[str], n_per_robot: int | Sequence[int],
                           planner: PlannerConfig | None = None, seed: int = MOTION_DATA_SEED,
                           camera: str | None = None, config: ObjectMotionConfig | None = None,
                           workers: int | None = None, progress: bool = True, ckpt: str | None = None,
                           policy: str = "learned", steps: int = 15, push_weight: float = 0.0,
                           push_path_weight: float = 0.0) -> MotionSamples:
    """The samples of ``n_per_robot`` pushing starts per robot (tasks of ``seed``; given a
    sequence, the starts of those indices), one file per start in ``out_dir``
    (``motion_<robot>_<i>.npz``): a collection stopped midway resumes, and one already made
    costs only reading; resumed with other settings (the planner, seed, camera, glimpse, or the
    labelled planner's checkpoints and weights: ``collection.json`` in the folder) it is refused.
    The default planner is the benchmark's.

    Without ``ckpt`` a start's samples are the oracle planner's first decision. With it, they
    are a whole episode of ``steps`` decisions of the learned ``policy`` planning with that
    model (an object model or an ensemble of them, comma-separated), labelled at each decision
    by the simulator: the states and the sequences the model's own planner reaches, where the
    first decisions of the oracle never go (a round of DAgger). ``push_weight`` and
    ``push_path_weight`` are that planner's push-point cost (:class:`PushPolicySpec`): the
    benchmark's learned rows charge 1 and 3, and their planner's episodes are the ones to label."""
    planner = planner or push_planner()
    glimpse = (config or ObjectMotionConfig()).glimpse
    if ckpt is None and (push_weight or push_path_weight):
        raise ConfigError("a push-point cost weighs the learned planner whose episodes are labelled: give a "
                          "checkpoint (the oracle's first decisions are sampled with the distance cost alone)")
    spec = None if ckpt is None else PushPolicySpec(policy, planner, ckpt, push_weight=push_weight,
                                                    push_path_weight=push_path_weight)
    if spec is not None and policy not in LEARNED:
        raise ConfigError(f"episodes to label are a learned planner's ({', '.join(LEARNED)}), not {policy}")
    for name in checkpoint_list(ckpt) if ckpt else []:
        load_predictor(name)  # a wrong checkpoint stops here, before any folder or worker
    out = Path(out_dir)
    threads = threads_per_worker(workers)
    starts = range(n_per_robot) if isinstance(n_per_robot, int) else list(n_per_robot)
    if not starts or min(starts) < 0:
        raise ConfigError(f"starts to collect must be at least one, each index >= 0, got {n_per_robot}")
    out.mkdir(parents=True, exist_ok=True)
    # A folder collected before manifests existed resumes unchecked, as it did.
    check_folder_settings(out / MANIFEST, _settings(planner, seed, camera, glimpse, spec, steps),
                          record=not any(out.glob(PATTERN)))
    span = max(starts) + 1  # a start's group is unique across the robots
    jobs = [_Job(PushTask(robot, i, seed, camera=camera), str(out / start_file(robot, i)),
                 k * span + i, planner, glimpse, threads, spec, steps)
            for k, robot in enumerate(robots) for i in starts]
    paths = list(map_progress(_collect, jobs, workers=workers, desc="object starts" if spec is None else "episodes",
                              unit="start" if spec is None else "episode", progress=progress, min_items=2))
    return load_files([Path(p) for p in paths])
