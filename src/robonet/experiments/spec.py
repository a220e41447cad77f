"""The experiment suite's vocabulary: data drawn from collected pools, training runs,
evaluations, the cells of a table and the comparisons an experiment reports.

Everything here is plain frozen data, so a cell's identity is its content: the runner keys
its caches by these values, and changing a budget or a data count makes a new cell rather
than reusing a stale one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import asdict, dataclass, field

from robonet.control.tasks.reach import TRAIN_CAMERAS
from robonet.errors import ConfigError

# What a cell's models learn and are scored on: "reach", goal-image reaching with the inverse
# model trained on exploration trajectories; "push", designated-pixel pushing with the object
# model trained on pushing starts (the planner's sampled sequences, labelled by the simulator).
TASKS = ("reach", "push")


def _check_task(task: str) -> None:
    if task not in TASKS:
        raise ConfigError(f"unknown task {task!r}; known: {', '.join(TASKS)}")


def digest(value: object) -> str:
    """A short stable name for a spec's content (12 hex digits of a SHA-256)."""
    return hashlib.sha256(json.dumps(asdict(value), sort_keys=True).encode()).hexdigest()[:12]  # type: ignore[arg-type]


@dataclass(frozen=True)
class Data:
    """For ``task`` "reach": the first ``per_robot`` exploration trajectories of each of
    ``robots`` in the plain reaching lab, filmed by every one of ``cameras``. For "push": the
    first ``per_robot`` pushing starts of each (task seed ``seed``), start i seen by camera i
    mod len(``cameras``), each the oracle planner's first decision at a step of ``step``
    metres, every sampled sequence labelled by the simulator: a start's labels are pixels of
    the camera that saw it. Either way a sample depends only on (seed, robot, index and, for
    pushing, camera), so a smaller selection is a prefix of a larger one."""

    robots: tuple[str, ...]
    per_robot: int
    cameras: tuple[str, ...] = TRAIN_CAMERAS
    seed: int = 0
    task: str = "reach"
    step: float | None = None  # "push": the planner's largest step in x and y of the labelled sequences

    def __post_init__(self) -> None:
        _check_task(self.task)
        if not self.cameras:
            raise ConfigError("data needs at least one camera")
        if self.task == "push" and self.step is None:
            raise ConfigError("pushing starts are sampled at a given planner step")

    def describe(self) -> str:
        if self.task == "push" and len(self.cameras) == 1:
            return f"{self.per_robot} x {'+'.join(self.robots)} starts"
        views = f"{len(self.cameras)} views" if len(self.cameras) > 1 else f"1 view ({self.cameras[0]})"
        what = " starts" if self.task == "push" else ""
        return f"{self.per_robot} x {'+'.join(self.robots)}{what}, {views}"


@dataclass(frozen=True)
class Training:
    """A run of ``steps`` on ``data`` (an inverse model on reaching data, an object model on
    pushing starts), from scratch or fine-tuned from the run ``init`` of the same seed. Steps,
    not minutes: a cell must come out the same on a faster machine."""

    name: str
    data: Data
    steps: int
    init: Training | None = None
    lr: float | None = None  # None: the model's default
    batch_size: int = 32
    step_bound: float | None = None  # "push": the object model's bound on a predicted step (pixels)

    def __post_init__(self) -> None:
        if self.init is not None and self.init.data.task != self.data.task:
            raise ConfigError(f"{self.name}: fine-tuned on {self.data.task} data from a {self.init.data.task} run")
        if self.step_bound is not None and self.data.task != "push":
            raise ConfigError(f"{self.name}: a step bound is the object model's, for pushing runs")
        if self.init is not None and self.init.step_bound != self.step_bound:
            raise ConfigError(f"{self.name}: fine-tuning keeps the model's step bound ({self.init.step_bound})")

    def runs(self) -> list[Training]:
        """This run and the runs it starts from, the earliest first."""
        return [*(self.init.runs() if self.init else []), self]


@dataclass(frozen=True)
class Evaluation:
    """``tasks`` seeded tasks of ``task`` ("reach" or "push") for ``robot``, seen by ``cameras``
    (cycled over the tasks), labelled ``view`` ("seen" or "heldout") in the tables. The random
    and oracle rows run the first ``baseline_tasks`` of them (None: all): the pushing oracle
    pays physics for every sampled sequence, a minute of a core per episode."""

    robot: str
    view: str
    cameras: tuple[str, ...]
    tasks: int = 40  # episodes cost seconds where training costs minutes: many, for narrow errors
    seed: int = 0
    task: str = "reach"
    baseline_tasks: int | None = None
    # "push": the planners' cost beyond the object's distance (PixelMPC's push_weight, push_path_weight)
    push_weight: float = 0.0
    push_path_weight: float = 0.0

    def __post_init__(self) -> None:
        _check_task(self.task)
        if not self.cameras:
            raise ConfigError("an evaluation needs at least one camera")
        if self.task == "reach" and (self.push_weight or self.push_path_weight):
            raise ConfigError("push weights weigh a pushing planner's cost, not reaching")
        if self.baseline_tasks is not None and not 1 <= self.baseline_tasks <= self.tasks:
            raise ConfigError(f"baseline_tasks must lie in 1..{self.tasks}, got {self.baseline_tasks}")

    @property
    def baseline(self) -> Evaluation:
        """The same tasks, as many as the baselines run."""
        return dataclasses.replace(self, tasks=self.baseline_tasks or self.tasks, baseline_tasks=None)


@dataclass(frozen=True)
class Cell:
    """One row of an experiment's table: a training recipe, evaluated on its views, per seed."""

    name: str
    training: Training
    evaluations: tuple[Evaluation, ...]

    def __post_init__(self) -> None:
        wrong = [e.task for e in self.evaluations if e.task != self.training.data.task]
        if wrong:
            raise ConfigError(f"{self.name}: trained on {self.training.data.task} data, scored on {wrong[0]} tasks")


@dataclass(frozen=True)
class Comparison:
    """A summary figure: ``metric`` of cell ``a`` minus cell ``b`` on ``view`` (mean over
    seeds), under ``key``, with its standard error under ``key + "_se"``."""

    key: str
    a: str
    b: str
    view: str = "seen"
    metric: str = "success"  # or "final_distance_cm"
    paper: float | None = None  # the same difference in the paper, where it reported both rows


@dataclass(frozen=True)
class Experiment:
    """A table of cells, its comparisons, and what the paper reported for the same rows."""

    name: str
    title: str
    question: str
    cells: tuple[Cell, ...]
    comparisons: tuple[Comparison, ...]
    paper: dict[str, str] = field(default_factory=dict)  # cell name -> the paper's figure, as text
    seeds: tuple[int, ...] = (0, 1)

    def cell(self, name: str) -> Cell:
        return next(c for c in self.cells if c.name == name)

    @property
    def task(self) -> str:
        """What its cells are scored on (one task per experiment, so one report holds it)."""
        tasks = {e.task for c in self.cells for e in c.evaluations}
        if len(tasks) != 1:
            raise ConfigError(f"{self.name}: cells scored on {', '.join(sorted(tasks))}; one task per experiment")
        return tasks.pop()
