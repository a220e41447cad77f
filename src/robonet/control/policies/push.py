"""The pushing task's policies: random exploration, or visual MPC behind a predictor.

Every policy sees what a real robot would give it (the camera frames at the planner's size
and the actions executed so far) plus the task's designated and goal pixels; only the
oracle's predictor and the tracked planner's tracker look inside the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache, partial

import numpy as np
import torch

from robonet.collect import GaussianPolicy
from robonet.collect import Observation as StateObservation
from robonet.control.footprints import CommandedFootprints
from robonet.control.learned import EnsemblePredictor, checkpoint_list, load_predictor, model_count
from robonet.control.oracle import PoseNoise, SimOracle
from robonet.control.policies.base import Choice, Observation, Policy
from robonet.control.push_config import LEARNED, ORACLE, PLANNERS, POLICIES
from robonet.control.tasks.push import PushScene
from robonet.errors import ConfigError
from robonet.planning import PixelMPC, PlannerConfig, expected_pixels, point_maps
from robonet.planning.interface import Predictor
from robonet.planning.optimizer import LAST_WEIGHT


class RandomPusher(Policy):
    """RoboNet's exploration noise (truncated Gaussian deltas), as the floor of the benchmark."""

    name = "random"

    def __init__(self, scene: PushScene):
        self.policy = GaussianPolicy()
        self.policy.reset(scene.rng)

    def act(self, obs: Observation) -> Choice:
        robot = obs.scene.robot
        state = StateObservation(robot.state(), robot.finger_sensor(), robot.gripper_command, obs.t)
        return Choice(self.policy.act(state)[:4])


def _observed(scene: PushScene) -> torch.Tensor:
    """The designated-pixel map where the object is seen now: its projected centre."""
    return point_maps(torch.from_numpy(scene.object_pixel()), scene.plan_size)


class PixelPlanner(Policy):
    """Designated-pixel visual MPC: replan every step; between steps the pixel is carried by
    the predicted transport of the executed action or, with ``tracked``, re-read where a
    tracker sees it. The simulator is that tracker here (the object's projected centre, as a
    perfect point tracker would report it); on a robot it would be one that follows the
    object in the camera's frames."""

    def __init__(self, scene: PushScene, predictor, config: PlannerConfig, context: int, tracked: bool = False,
                 name: str = "planner", disagreement: float = 0.0, footprints: CommandedFootprints | None = None,
                 last_weight: float = LAST_WEIGHT, push_weight: float = 0.0, push_path_weight: float = 0.0):
        goals = torch.from_numpy(scene.goal_pixel()).float()
        self.mpc = PixelMPC(predictor, goals, config, last_weight=last_weight, disagreement=disagreement,
                            push_weight=push_weight, push_path_weight=push_path_weight)
        self.maps = _observed(scene)
        self.context_frames, self.tracked, self.name = context, tracked, name
        self.footprints = footprints

    def context(self, obs: Observation) -> tuple:
        """What the planner plans from at this step (:meth:`PixelMPC.act`'s arguments): the
        last context frames, the actions between them, the designated pixels' maps, the
        states and the footprints of sampled sequences."""
        n = self.context_frames
        context_frames = torch.stack(obs.frames[-n:])
        context_actions = torch.from_numpy(np.stack(obs.actions[-(n - 1):])[:, :4]).float() if n > 1 \
            else torch.zeros(0, 4)
        # A model that reads states raises without them; one that does not drops them.
        context_states = torch.from_numpy(np.stack(obs.states[-n:])).float() if obs.states else None
        footprints = None if self.footprints is None else partial(self.footprints, obs.actions)
        return context_frames, context_actions, self.maps, context_states, footprints

    def act(self, obs: Observation, executed: int = 1) -> Choice:
        """``executed``: how many of the plan's actions run before the next call (MPC executes
        one; a recording of the planner's open-loop plans, more)."""
        if self.tracked:
            self.maps = _observed(obs.scene)
        context = self.context(obs)
        belief = expected_pixels(self.maps).numpy()
        decision = self.mpc.act(*context, executed=executed)
        self.maps = decision.maps
        return Choice(decision.action, belief, decision.predicted_track, decision.plan.actions)


@lru_cache(maxsize=4)
def _learned(ckpt: str, precision: str, gate_sharpness: float) -> Predictor:
    # One model load per worker process, however many tasks it runs.
    return load_predictor(ckpt, precision, gate_sharpness)


def _predictor(ckpts: str, precision: str, gate_sharpness: float) -> Predictor:
    """One checkpoint's predictor, or the ensemble of comma-separated checkpoints' models (an
    ensemble's file among them gives each of its models)."""
    members: list[Predictor] = []
    for name in checkpoint_list(ckpts):
        one = _learned(name, precision, gate_sharpness)
        members += one.members if isinstance(one, EnsemblePredictor) else [one]
    return members[0] if len(members) == 1 else EnsemblePredictor(members)


@dataclass(frozen=True)
class PushPolicySpec:
    """A recipe for a pushing policy, built per task: plain data, so worker processes can receive it."""

    policy: str
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    ckpt: str | None = None
    precision: str = "auto"
    disagreement: float = 0.0  # an ensemble's cost: the models' mean plus this many standard deviations
    gate_sharpness: float = 1.0  # a factor on the models' contact-gate logits (ContactGate.sharpness)
    last_weight: float = LAST_WEIGHT  # the cost's weight of a plan's last step (each earlier one weighs 1)
    push_weight: float = 0.0  # the cost's weight of the tool's distance from the push point (push_point_cost)
    push_path_weight: float = 0.0  # ... of that distance's mean over the plan's steps (PixelMPC)
    oracle_noise_mm: float = 0.0  # the oracle's belief of the object's position, off by this s.d. (PoseNoise)
    oracle_noise_deg: float = 0.0  # ... and of its yaw
    oracle_noise_fixed: bool = False  # ... drawn once for the episode instead of at every decision

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ConfigError(f"unknown {self.policy} policy; known: {', '.join(POLICIES)}")
        if self.policy in LEARNED and not self.ckpt:
            raise ConfigError(f"the {self.policy} policy needs a video-model checkpoint (--ckpt, from robonet train)")
        if self.disagreement < 0:
            raise ConfigError(f"disagreement must be >= 0, got {self.disagreement}")
        if self.disagreement and (self.policy not in LEARNED or model_count(self.ckpt) < 2):
            raise ConfigError("a disagreement cost needs an ensemble: several comma-separated checkpoints "
                              "or an ensemble's file")
        if self.gate_sharpness <= 0:
            raise ConfigError(f"gate_sharpness must be positive, got {self.gate_sharpness}")
        if self.gate_sharpness != 1.0 and self.policy not in LEARNED:
            raise ConfigError(f"the {self.policy} policy has no contact gate to sharpen")
        if self.last_weight <= 0:
            raise ConfigError(f"last_weight must be positive, got {self.last_weight}")
        if self.oracle_noise_fixed and not (self.oracle_noise_mm or self.oracle_noise_deg):
            raise ConfigError("oracle_noise_fixed holds a draw of the oracle's noise: give it one (mm or degrees)")
        for names, readers, does in ((("oracle_noise_mm", "oracle_noise_deg", "oracle_noise_fixed"), ORACLE,
                                      "perturbs the oracle's simulation"),
                                     (("push_weight", "push_path_weight"), PLANNERS, "weighs a planner's cost")):
            for name in names:
                value = getattr(self, name)
                if value < 0 or (value and self.policy not in readers):
                    raise ConfigError(f"{name} must be >= 0 and {does}, got {value} for the {self.policy} policy")

    def build(self, scene: PushScene) -> Policy:
        if self.policy == "random":
            return RandomPusher(scene)
        if self.policy == "oracle":
            noise = PoseNoise(self.oracle_noise_mm / 1000, np.radians(self.oracle_noise_deg), self.oracle_noise_fixed)
            oracle = SimOracle(scene.robot, [scene.body], scene.matrix, scene.plan_size, noise,
                               np.random.default_rng([scene.task.seed, scene.task.index, 11]))
            return PixelPlanner(scene, oracle, self.planner, context=1, name=self.policy,
                                push_weight=self.push_weight, push_path_weight=self.push_path_weight,
                                footprints=CommandedFootprints(scene, 1) if self._pushes else None)
        predictor = _predictor(self.ckpt, self.precision, self.gate_sharpness)
        if predictor.image_size != scene.plan_size:
            raise ValueError(f"{self.ckpt}: the model predicts {predictor.image_size} frames, "
                             f"the task plans at {scene.plan_size}")
        return PixelPlanner(scene, predictor, self.planner, context=predictor.context_frames,
                            tracked=self.policy == "learned-tracked", name=self.policy,
                            disagreement=self.disagreement, last_weight=self.last_weight,
                            push_weight=self.push_weight, push_path_weight=self.push_path_weight,
                            # Computed for every sampled sequence: only for a model or a cost that reads them.
                            footprints=CommandedFootprints(scene, predictor.context_frames)
                            if predictor.reads_tool_points or self._pushes else None)

    @property
    def _pushes(self) -> bool:
        """Whether the cost charges for the tool's distance from the push point (it reads footprints)."""
        return bool(self.push_weight or self.push_path_weight)
