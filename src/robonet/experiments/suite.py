"""The paper's experiments (Dasari et al., 2019, sections 6.1-6.3), mapped onto the simulated
lab twice: with the inverse model on goal-image reaching, and with the object model on
designated-pixel pushing (the pushing benchmark's planner and cost).

The lab's robots stand in for the paper's: kuka for the KUKA iiwa, panda for the Franka,
baxter for the Baxter, sawyer as the single-robot source. Everything is scaled to a 2-core
CPU: 48x64 frames, a few hundred trajectories or pushing starts where the paper had tens of
thousands, and "few" target samples against four times as many (the paper's 400 and 1,800).
What was scaled is said in the report beside each figure.
"""

from __future__ import annotations

from dataclasses import dataclass

from robonet.control.push_config import MOTION_DATA_SEED
from robonet.control.tasks.reach import HELDOUT_CAMERA, TRAIN_CAMERAS
from robonet.experiments.spec import Cell, Comparison, Data, Evaluation, Experiment, Training
from robonet.sim.cameras import (
    NAMED_CAMERAS,
    ROUND_TOP_HELDOUT,
    ROUND_TOP_LOWER,
    ROUND_TOP_TRAIN,
    round_top_views,
)
from robonet.sim.names import ROBOT_NAMES


@dataclass(frozen=True)
class Recipe:
    """One task's data sizes, training budgets and evaluation: what every experiment on it shares.

    Every training run takes the same optimiser steps, fine-tuning a further share of them on
    top of a pretraining run: what differs between the cells is the data, never the compute."""

    task: str
    pretrain_per_robot: int
    few: int  # target-robot samples: the paper's 400 ...
    many: int  # ... and its 1,800
    fewest: int | None  # beyond the paper: where a recipe from scratch has too little to learn from
    steps: int
    finetune_steps: int
    lr: float | None  # None: the model's default
    finetune_lr: float
    batch_size: int
    cameras: tuple[str, ...]
    eval_tasks: int
    baseline_tasks: int | None = None
    step: float | None = None  # pushing: the planner's step of the labelled sequences
    push_weight: float = 0.0
    push_path_weight: float = 0.0
    prefix: str = ""  # of run names and summary keys, so the two tasks' never meet
    step_bound: float | None = None  # pushing: the object model's bound on a predicted step (pixels)

    def data(self, robots: tuple[str, ...], n: int, cameras: tuple[str, ...] | None = None) -> Data:
        """``n`` samples of each of ``robots``, seen by ``cameras`` (None: the recipe's)."""
        cameras = cameras or self.cameras
        if self.task == "push":
            return Data(robots, n, cameras, MOTION_DATA_SEED, "push", self.step)
        return Data(robots, n, cameras)

    def scored(self, robot: str, view: str, cameras: tuple[str, ...] | None = None) -> Evaluation:
        """This recipe's evaluation of ``robot`` on ``cameras`` (None: the recipe's), labelled ``view``."""
        return Evaluation(robot, view, cameras or self.cameras, self.eval_tasks, task=self.task,
                          baseline_tasks=self.baseline_tasks, push_weight=self.push_weight,
                          push_path_weight=self.push_path_weight)

    def seen(self, robot: str) -> tuple[Evaluation, ...]:
        return (self.scored(robot, "seen"),)

    def pretrained(self, robots: tuple[str, ...], per_robot: int | None = None) -> Training:
        return self.run(f"{self.prefix}pretrain-{'+'.join(robots)}",
                         self.data(robots, per_robot or self.pretrain_per_robot))

    def finetuned(self, base: Training, robot: str, n: int) -> Training:
        return self.run(f"{base.name}.finetune-{robot}-{n}", self.data((robot,), n), base)

    def scratch(self, robot: str, n: int) -> Training:
        return self.run(f"{self.prefix}scratch-{robot}-{n}", self.data((robot,), n))

    def run(self, name: str, data: Data, init: Training | None = None) -> Training:
        """A run of this recipe: from scratch at its budget, or fine-tuned from ``init`` at its
        fine-tuning budget."""
        steps, lr = (self.steps, self.lr) if init is None else (self.finetune_steps, self.finetune_lr)
        return Training(name, data, steps, init=init, lr=lr, batch_size=self.batch_size, step_bound=self.step_bound)


# Reaching: 30-step exploration trajectories filmed by five cameras. At lr 1e-3 (TrainConfig's
# default) three of the first four runs here never left the zero-motion answer (validation L1
# 0.829 = zero motion's, for all 4,000 steps); at 3e-4 the same data and seed had left it by
# step 400 (0.58 at 1,500 steps).
REACH = Recipe("reach", pretrain_per_robot=150, few=50, many=200, fewest=10, steps=5000, finetune_steps=2000,
               lr=3e-4, finetune_lr=1e-4, batch_size=32, cameras=TRAIN_CAMERAS, eval_tasks=40)
# Pushing: each start is the oracle's first decision at the planner's 1.5 cm step, 180 labelled
# sequences (about 8 s of a core). The object model's own training recipe (robonet object train),
# with its predicted step bounded: runs diverged here at the model's lr, first while the robotiq
# gripper (kuka's, ur5e's) flung objects and once more after it was damped; bounded, all 26 finish
# (docs/models.md, rounds 26-27). The planner's cost is the shipped push-object model's card
# (tests/test_experiments.py checks it); the oracle, a minute of a core per episode, runs the
# first 10 tasks of each robot.
PUSH = Recipe("push", pretrain_per_robot=120, few=30, many=120, fewest=None, steps=4000, finetune_steps=1600,
              lr=None, finetune_lr=5e-4, batch_size=256, cameras=("workspace-top",), eval_tasks=50,
              baseline_tasks=10, step=0.015, push_weight=1.0, push_path_weight=3.0, prefix="push-", step_bound=16.0)

VIEW_TRAJECTORIES = 200
SINGLE_VIEW = "sim103"  # the most frontal of the five training views
HELDOUT_VIEWS = (HELDOUT_CAMERA, "sim032", "sim053")  # azimuths 16, -10 and 36 degrees; none trained on
# Pushing: workspace-top, which the pushing benchmark and cells use, and four views round it
# (robonet.sim.cameras.workspace_view); the held-out three lie between them. As many starts as
# a pretraining robot's.
PUSH_VIEWS = ("workspace-top", *round_top_views(ROUND_TOP_TRAIN, 0))
PUSH_HELDOUT_VIEWS = round_top_views(ROUND_TOP_HELDOUT, 0)
# The same azimuths 20 degrees lower: views that differ from workspace-top by more than a turn.
PUSH_LOW_VIEWS = ("workspace-top", *round_top_views(ROUND_TOP_TRAIN, ROUND_TOP_LOWER))
PUSH_LOW_HELDOUT_VIEWS = round_top_views(ROUND_TOP_HELDOUT, ROUND_TOP_LOWER)


def _others(target: str) -> tuple[str, ...]:
    return tuple(r for r in ROBOT_NAMES if r != target)


def transfer(name: str, robot: str, title: str, paper: tuple[str, str, str], paper_gains: tuple[float, float],
             recipe: Recipe = REACH) -> Experiment:
    """Pretrain on every other robot, fine-tune on a few target samples; against training on
    those few alone and on four times as many. Beyond the paper's rows: the pretrained model
    with no target data at all, and (where the recipe names a fewest) both recipes on fewer
    target samples still (in the reaching lab 50 trajectories from scratch were already enough
    to reach as often as fine-tuning)."""
    r, key = recipe, name.replace("-", "_")
    base = r.pretrained(_others(robot))
    fine, alone = (Cell(f"pretrained on the others, fine-tuned on {r.few}", r.finetuned(base, robot, r.few),
                        r.seen(robot)),
                   Cell(f"scratch, {r.few}", r.scratch(robot, r.few), r.seen(robot)))
    many = Cell(f"scratch, {r.many}", r.scratch(robot, r.many), r.seen(robot))
    zero = Cell(f"pretrained on the others, no {robot} data", base, r.seen(robot))
    cells = [fine, alone, many, zero]
    comparisons = [Comparison(f"{key}_finetune_minus_scratch", fine.name, alone.name, paper=paper_gains[0]),
                   Comparison(f"{key}_finetune_minus_scratch_distance_cm", fine.name, alone.name,
                              metric="final_distance_cm"),
                   Comparison(f"{key}_finetune_minus_scratch_many", fine.name, many.name, paper=paper_gains[1])]
    if r.fewest is None:
        comparisons.append(Comparison(f"{key}_zero_shot_minus_scratch", zero.name, alone.name))
    else:
        cells += [Cell(f"pretrained on the others, fine-tuned on {r.fewest}", r.finetuned(base, robot, r.fewest),
                       r.seen(robot)),
                  Cell(f"scratch, {r.fewest}", r.scratch(robot, r.fewest), r.seen(robot))]
        comparisons += [Comparison(f"{key}_finetune_minus_scratch_{r.fewest}", cells[4].name, cells[5].name),
                        Comparison(f"{key}_zero_shot_minus_scratch_{r.fewest}", zero.name, cells[5].name)]
    return Experiment(name, title, f"Does pretraining on other robots make {r.few} {robot} "
                      f"{'pushing starts' if r.task == 'push' else 'trajectories'} worth more?",
                      tuple(cells), tuple(comparisons), paper=dict(zip((c.name for c in cells), paper, strict=False)))


def viewpoints(name: str = "views", recipe: Recipe = REACH, views: tuple[str, ...] = TRAIN_CAMERAS,
               single: str = SINGLE_VIEW, heldout: tuple[str, ...] = HELDOUT_VIEWS,
               count: int = VIEW_TRAJECTORIES) -> Experiment:
    """The same ``count`` sawyer samples seen by every one of ``views`` or by ``single`` alone
    (pushing: each start by one of them, in turn), scored on ``single`` and on ``heldout``."""
    r, key, push = recipe, name.replace("-", "_"), recipe.task == "push"
    evaluations = (r.scored("sawyer", "seen", (single,)), r.scored("sawyer", "heldout", heldout))
    multi = Cell(f"{len(views)} views", r.run(f"{r.prefix}views-multi", r.data(("sawyer",), count, views)),
                 evaluations)
    one = Cell("1 view", r.run(f"{r.prefix}views-single", r.data(("sawyer",), count, (single,))), evaluations)
    what = "pushing starts" if push else "trajectories"
    others = sorted(NAMED_CAMERAS[v].elevation for v in (*views, *heldout) if v != single)
    where = f" (pushing; the other views at {others[0]:.0f}-{others[-1]:.0f} degrees' elevation)" if push else ""
    return Experiment(
        name, f"Viewpoints: many cameras against one{where}",
        f"With the same {count} sawyer {what} {'each seen by one of' if push else 'filmed by'} {len(views)} "
        f"cameras or {'all by' if push else 'by'} one, how well does the model "
        f"{'push' if push else 'reach'} on the one view, and on views it never saw?",
        (multi, one),
        (Comparison(f"{key}_heldout_gain_cm", one.name, multi.name, "heldout", "final_distance_cm", 23.2 - 16.2),
         Comparison(f"{key}_seen_gain_cm", one.name, multi.name, "seen", "final_distance_cm", 14.8 - 9.0),
         Comparison(f"{key}_heldout_success_gain", multi.name, one.name, "heldout")),
        paper={multi.name: "9.0 cm seen / 16.2 cm held out (real Sawyer, visual foresight)",
               one.name: "14.8 cm seen / 23.2 cm held out"})


def baxter(name: str = "baxter", recipe: Recipe = REACH) -> Experiment:
    r, key = recipe, name.replace("-", "_")
    everyone, sawyer = _others("baxter"), ("sawyer",)
    on_all = r.finetuned(r.pretrained(everyone), "baxter", r.few)
    on_sawyer = r.finetuned(r.pretrained(sawyer, r.pretrain_per_robot * len(everyone)), "baxter", r.few)
    cells = (Cell(f"pretrained on sawyer, fine-tuned on {r.few}", on_sawyer, r.seen("baxter")),
             Cell(f"pretrained on all others, fine-tuned on {r.few}", on_all, r.seen("baxter")),
             Cell(f"scratch, {r.few}", r.scratch("baxter", r.few), r.seen("baxter")))
    what = "pushing starts" if r.task == "push" else "trajectories"
    return Experiment(
        name, f"Baxter: pretraining on one robot against all{' (pushing)' if r.task == 'push' else ''}",
        f"Fine-tuned on {r.few} baxter {what}, is a model pretrained on {r.pretrain_per_robot * len(everyone)} "
        f"sawyer {what} better or worse than one pretrained on as many from all five other robots?",
        cells, (Comparison(f"{key}_all_minus_single", cells[1].name, cells[0].name, paper=0.58 - 0.83),
                Comparison(f"{key}_single_minus_scratch", cells[0].name, cells[2].name, paper=0.83 - 0.33),
                Comparison(f"{key}_all_minus_scratch", cells[1].name, cells[2].name, paper=0.58 - 0.33)),
        paper=dict(zip((c.name for c in cells), ("83% (Sawyer-pretrained)", "58% (RoboNet-pretrained)", "33%"),
                       strict=True)))


_KUKA_PAPER = ("40% (pretrained on RoboNet without Kuka, fine-tuned on 400)", "10% (scratch, 400)",
               "30% (scratch, 1,800)")
_FRANKA_PAPER = ("40%", "20%", "35%")
EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (
    viewpoints(),
    transfer("kuka", "kuka", "A new robot from few trajectories: KUKA (kuka)", _KUKA_PAPER,
             (0.40 - 0.10, 0.40 - 0.30)),
    transfer("franka", "panda", "The same for the Franka (panda)", _FRANKA_PAPER, (0.40 - 0.20, 0.40 - 0.35)),
    baxter(),
    transfer("kuka-push", "kuka", "Pushing: a new robot from few pushing starts (kuka)", _KUKA_PAPER,
             (0.40 - 0.10, 0.40 - 0.30), PUSH),
    transfer("franka-push", "panda", "Pushing: the same for the Franka (panda)", _FRANKA_PAPER,
             (0.40 - 0.20, 0.40 - 0.35), PUSH),
    baxter("baxter-push", PUSH),
    viewpoints("views-push", PUSH, PUSH_VIEWS, PUSH_VIEWS[0], PUSH_HELDOUT_VIEWS, PUSH.pretrain_per_robot),
    viewpoints("views-push-low", PUSH, PUSH_LOW_VIEWS, PUSH_LOW_VIEWS[0], PUSH_LOW_HELDOUT_VIEWS,
               PUSH.pretrain_per_robot),
)}
