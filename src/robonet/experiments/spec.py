"""The experiment suite's vocabulary: data drawn from collected pools, training runs,
evaluations, the cells of a table and the comparisons an experiment reports.

Everything here is plain frozen data, so a cell's identity is its content: the runner keys
its caches by these values, and changing a budget or a data count makes a new cell rather
than reusing a stale one.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

from robonet.control.tasks.reach import TRAIN_CAMERAS


def digest(value: object) -> str:
    """A short stable name for a spec's content (12 hex digits of a SHA-256)."""
    return hashlib.sha256(json.dumps(asdict(value), sort_keys=True).encode()).hexdigest()[:12]  # type: ignore[arg-type]


@dataclass(frozen=True)
class Data:
    """The first ``per_robot`` exploration trajectories of each of ``robots`` in the plain
    reaching lab, filmed by every one of ``cameras``. A trajectory's motion depends only on
    (seed, robot, index), so a smaller selection is a prefix of a larger one and a pool filmed
    by other cameras holds the same motions."""

    robots: tuple[str, ...]
    per_robot: int
    cameras: tuple[str, ...] = TRAIN_CAMERAS
    seed: int = 0

    def describe(self) -> str:
        views = f"{len(self.cameras)} views" if len(self.cameras) > 1 else f"1 view ({self.cameras[0]})"
        return f"{self.per_robot} x {'+'.join(self.robots)}, {views}"


@dataclass(frozen=True)
class Training:
    """An inverse-model run of ``steps`` on ``data``, from scratch or fine-tuned from the
    run ``init`` of the same seed. Steps, not minutes: a cell must come out the same on a
    faster machine."""

    name: str
    data: Data
    steps: int
    init: Training | None = None
    lr: float | None = None  # None: the inverse model's default
    batch_size: int = 32

    def runs(self) -> list[Training]:
        """This run and the runs it starts from, the earliest first."""
        return [*(self.init.runs() if self.init else []), self]


@dataclass(frozen=True)
class Evaluation:
    """Reaching tasks for ``robot``, seen by ``cameras`` (cycled over the tasks), labelled
    ``view`` ("seen" or "heldout") in the tables."""

    robot: str
    view: str
    cameras: tuple[str, ...]
    tasks: int = 40  # episodes cost seconds where training costs minutes: many, for narrow errors
    seed: int = 0


@dataclass(frozen=True)
class Cell:
    """One row of an experiment's table: a training recipe, evaluated on its views, per seed."""

    name: str
    training: Training
    evaluations: tuple[Evaluation, ...]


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
