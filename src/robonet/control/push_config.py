"""What the pushing benchmark runs, as one dataclass: its fields are ``robonet bench push``'s
options too (:mod:`robonet.flags`). It imports neither the simulator nor the policies, so
building the command line does not load MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from robonet.errors import ConfigError, require_positive
from robonet.flags import option
from robonet.models.choices import PRECISIONS
from robonet.planning.optimizer import LAST_WEIGHT, PlannerConfig
from robonet.sim.names import robot_list

MOTION_DATA_SEED = 4000  # task seeds of the object model's starts: apart from the benchmark's and the candidates'

if TYPE_CHECKING:
    from robonet.control.policies.push import PushPolicySpec
    from robonet.control.tasks.push import PushTask

POLICIES = ("random", "oracle", "learned", "learned-tracked")
# The learned planners, one carrying the designated pixel by its own predictions (the
# original's "predictor propagation"), one re-reading it from a tracker every step.
LEARNED = ("learned", "learned-tracked")
ORACLE = ("oracle",)
PLANNERS = (*ORACLE, *LEARNED)  # every policy that plans, and so has a cost


PUSH_STEP = 0.06  # metres: the planners' largest step in x and y, RoboNet's exploration deltas


def push_planner(samples: int = 60, horizon: int = 8, iterations: int = 3, seed: int = 0,
                 step: float = PUSH_STEP) -> PlannerConfig:
    """CEM over (dx, dy, dz) for pushing; yaw is held (its std at the floor), the gripper is autograsp's.

    By default the spread matches RoboNet's exploration deltas (a few cm per step), which is
    what the video model saw in training. ``step`` bounds each step in x and y (its sampling
    spread is half that): the object model's planner pushes better with short steps, whose
    pushes are gentler and more predictable (docs/models.md, round 21).
    """
    if step <= 0:
        raise ConfigError(f"the planner's step must be positive, got {step}")
    return PlannerConfig(samples=samples, horizon=horizon, iterations=iterations, method="cem",
                         std=(step / 2, step / 2, 0.05, 0.0), low=(-step, -step, -0.08, 0.0),
                         high=(step, step, 0.08, 0.0), beta=0.5, seed=seed)


@dataclass
class ControlBenchConfig:
    """Which tasks, which agents, how hard each may think. Sample counts are per policy,
    since the oracle pays physics and the learned model pays network time."""

    robots: tuple[str, ...] = field(default=("sawyer", "panda", "widowx"), metadata=option(
        "comma-separated simulated robots", parse=robot_list))
    per_robot: int = field(default=10, metadata=option("seeded tasks per robot", flag="tasks"))
    seed: int = field(default=0, metadata=option("the tasks' seed (and the planners')"))
    steps: int = field(default=15, metadata=option("actions per episode"))
    policies: tuple[str, ...] = field(default=("random", "oracle", "learned"), metadata=option(
        f"comma-separated, of {', '.join(POLICIES)}: random actions, the simulator as the planner's model, the "
        "video model with the object's pixel carried by its own predictions, or re-read every step"))
    ckpt: str | None = field(default=None, metadata=option(
        "video-model checkpoint for the learned planners; several, comma-separated, plan with their ensemble "
        "(a plan costs the models' mean)"))
    disagreement: float = field(default=0.0, metadata=option(
        "with an ensemble, a plan costs the models' mean plus this many standard deviations of their costs"))
    gate_sharpness: float = field(default=1.0, metadata=option(
        "a factor on the learned models' contact-gate logits: above 1 pushes each gate towards 0 or 1"))
    last_weight: float = field(default=LAST_WEIGHT, metadata=option(
        "the learned planners' cost: the weight of the plan's last step against 1 for each earlier one"))
    push_weight: float = field(default=0.0, metadata=option(
        "every planner's cost (oracle and learned): this many times how far, in pixels, the plan leaves the tool "
        "from the point behind the object away from its goal; 0: the object's distance alone"))
    push_path_weight: float = field(default=0.0, metadata=option(
        "every planner's cost (oracle and learned): this many times the same distance's mean over the plan's "
        "steps, which keeps the tool behind the object on the line to its goal while it pushes"))
    oracle_noise_mm: float = field(default=0.0, metadata=option(
        "the oracle's simulation starts each decision with the object moved by a Gaussian draw of this s.d. "
        "(mm, in x and y), its tracks shifted back to start where the object is"))
    oracle_noise_deg: float = field(default=0.0, metadata=option(
        "... and turned by one of this s.d. (degrees, about the vertical)"))
    oracle_noise_fixed: bool = field(default=False, metadata=option(
        "the oracle's noise drawn once for the episode instead of at every decision: an error that repeats"))
    oracle: PlannerConfig = field(default_factory=push_planner)
    learned: PlannerConfig = field(default_factory=push_planner)
    precision: str = field(default="auto", metadata=option("the learned model's precision", choices=PRECISIONS))
    goal_distance: float = field(default=0.12, metadata=option("metres from the object to its goal"))
    radius: float = field(default=0.05, metadata=option("success radius around the goal, metres"))
    camera: str | None = field(default=None, metadata=option(
        "one named camera for every task instead of each task's own"))
    workers: int = field(default=2, metadata=option("episode processes"))
    out: str = field(default="bench_control", metadata=option("folder for control.json and the GIFs"))

    def __post_init__(self) -> None:
        # Zero tasks or steps would run nothing and report a success rate of nan.
        require_positive({"--tasks": self.per_robot, "--steps": self.steps, "--workers": self.workers,
                          "--goal-distance": self.goal_distance, "--radius": self.radius})

    def specs(self) -> list[PushPolicySpec]:
        from robonet.control.policies.push import PushPolicySpec

        if not self.policies:
            raise ConfigError("no policies to run")
        # A value out of range is refused by the PushPolicySpec of each policy that reads it.
        options = self.cost_options()
        for users, who, note in ((LEARNED, "a learned planner", ""), (PLANNERS, "a planner", " (oracle or learned)"),
                                 (ORACLE, "the oracle", "")):
            given = [f"--{name.replace('_', '-')}" for name, value, default, read_by in options
                     if read_by == users and value != default]
            if given and not set(self.policies) & set(users):
                raise ConfigError(f"{' and '.join(given)}: only {who} uses {'it' if len(given) == 1 else 'them'}"
                                  f"{note}, and none is run")

        def planner(policy: str) -> PlannerConfig:  # random actions plan nothing; PushPolicySpec rejects unknowns
            return self.oracle if policy == "oracle" else self.learned if policy in LEARNED else PlannerConfig()

        return [PushPolicySpec(p, planner(p), self.ckpt if p in LEARNED else None, self.precision,
                               **{name: value if p in read_by else default
                                  for name, value, default, read_by in options})
                for p in self.policies]

    def cost_options(self) -> tuple[tuple[str, object, object, tuple[str, ...]], ...]:
        """Each planner option that only some policies read: its field's name, its value here,
        what it is for the policies that do not read it, and the policies that do."""
        return (("disagreement", self.disagreement, 0.0, LEARNED),
                ("gate_sharpness", self.gate_sharpness, 1.0, LEARNED),
                ("last_weight", self.last_weight, LAST_WEIGHT, LEARNED),
                ("push_weight", self.push_weight, 0.0, PLANNERS),
                ("push_path_weight", self.push_path_weight, 0.0, PLANNERS),
                ("oracle_noise_mm", self.oracle_noise_mm, 0.0, ORACLE),
                ("oracle_noise_deg", self.oracle_noise_deg, 0.0, ORACLE),
                ("oracle_noise_fixed", self.oracle_noise_fixed, False, ORACLE))

    def tasks(self) -> list[PushTask]:
        from robonet.control.tasks.push import push_tasks

        return push_tasks(self.robots, self.per_robot, self.seed, (self.camera,), goal_distance=self.goal_distance,
                          radius=self.radius)
