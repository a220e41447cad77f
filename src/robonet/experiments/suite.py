"""The paper's experiments (Dasari et al., 2019, sections 6.1-6.3), mapped onto the simulated
lab with the inverse model on goal-image reaching.

The lab's robots stand in for the paper's: kuka for the KUKA iiwa, panda for the Franka,
baxter for the Baxter, sawyer as the single-robot source. Everything is scaled to a 2-core
CPU: 48x64 frames, 30-step exploration, a few hundred trajectories where the paper had
tens of thousands, and "few" target trajectories are 50 (the paper's 400) against 200 (its
1,800, the same 4x and a bit). What was scaled is said in the report beside each figure.
"""

from __future__ import annotations

from robonet.control.tasks.reach import HELDOUT_CAMERA, TRAIN_CAMERAS
from robonet.experiments.spec import Cell, Comparison, Data, Evaluation, Experiment, Training
from robonet.sim.names import ROBOT_NAMES

PRETRAIN_PER_ROBOT = 150
FEW, MANY = 50, 200  # target-robot trajectories: the paper's 400 and 1,800
FEWEST = 10  # beyond the paper: where a recipe from scratch has too little to learn from
VIEW_TRAJECTORIES = 200
# Every training run takes the same optimiser steps, fine-tuning a further 40% of them on top of
# a pretraining run: what differs between the cells is the data, never the compute it was given.
STEPS = 5000
FINETUNE_STEPS = 2000
# At lr 1e-3 (TrainConfig's default) three of the first four runs here never left the zero-motion
# answer (validation L1 0.829 = zero motion's, for all 4,000 steps); at 3e-4 the same data and
# seed had left it by step 400 (0.58 at 1,500 steps).
LR = 3e-4
FINETUNE_LR = 1e-4

SINGLE_VIEW = "sim103"  # the most frontal of the five training views
HELDOUT_VIEWS = (HELDOUT_CAMERA, "sim032", "sim053")  # azimuths 16, -10 and 36 degrees; none trained on


def _others(target: str) -> tuple[str, ...]:
    return tuple(r for r in ROBOT_NAMES if r != target)


def _seen(robot: str) -> tuple[Evaluation, ...]:
    return (Evaluation(robot, "seen", TRAIN_CAMERAS),)


def pretrained(robots: tuple[str, ...], per_robot: int = PRETRAIN_PER_ROBOT) -> Training:
    return Training(f"pretrain-{'+'.join(robots)}", Data(robots, per_robot), STEPS, lr=LR)


def finetuned(base: Training, robot: str, n: int) -> Training:
    return Training(f"{base.name}.finetune-{robot}-{n}", Data((robot,), n), FINETUNE_STEPS, init=base, lr=FINETUNE_LR)


def scratch(robot: str, n: int) -> Training:
    return Training(f"scratch-{robot}-{n}", Data((robot,), n), STEPS, lr=LR)


def transfer(name: str, robot: str, title: str, paper: tuple[str, str, str], key: str,
             paper_gains: tuple[float, float]) -> Experiment:
    """Pretrain on every other robot, fine-tune on a few target trajectories; against training
    on those few alone and on four times as many. Beyond the paper's rows: the pretrained model
    with no target data at all, and both recipes on fewer target trajectories still (in the lab
    50 trajectories from scratch were already enough to reach as often as fine-tuning)."""
    base = pretrained(_others(robot))
    cells = (Cell(f"pretrained on the others, fine-tuned on {FEW}", finetuned(base, robot, FEW), _seen(robot)),
             Cell(f"scratch, {FEW}", scratch(robot, FEW), _seen(robot)),
             Cell(f"scratch, {MANY}", scratch(robot, MANY), _seen(robot)),
             Cell(f"pretrained on the others, no {robot} data", base, _seen(robot)),
             Cell(f"pretrained on the others, fine-tuned on {FEWEST}", finetuned(base, robot, FEWEST), _seen(robot)),
             Cell(f"scratch, {FEWEST}", scratch(robot, FEWEST), _seen(robot)))
    return Experiment(name, title, f"Does pretraining on other robots make {FEW} {robot} trajectories worth more?",
                      cells, (Comparison(key, cells[0].name, cells[1].name, paper=paper_gains[0]),
                              Comparison(f"{key}_distance_cm", cells[0].name, cells[1].name,
                                         metric="final_distance_cm"),
                              Comparison(f"{name}_finetune_minus_scratch_many", cells[0].name, cells[2].name,
                                         paper=paper_gains[1]),
                              Comparison(f"{name}_finetune_minus_scratch_{FEWEST}", cells[4].name, cells[5].name),
                              Comparison(f"{name}_zero_shot_minus_scratch_{FEWEST}", cells[3].name, cells[5].name)),
                      paper=dict(zip((c.name for c in cells), paper, strict=False)))


def viewpoints() -> Experiment:
    multi = Cell(f"{len(TRAIN_CAMERAS)} views",
                 Training("views-multi", Data(("sawyer",), VIEW_TRAJECTORIES), STEPS, lr=LR),
                 (Evaluation("sawyer", "seen", (SINGLE_VIEW,)), Evaluation("sawyer", "heldout", HELDOUT_VIEWS)))
    single = Cell("1 view", Training("views-single", Data(("sawyer",), VIEW_TRAJECTORIES, (SINGLE_VIEW,)),
                                     STEPS, lr=LR),
                  multi.evaluations)
    return Experiment(
        "views", "Viewpoints: many cameras against one",
        f"With the same {VIEW_TRAJECTORIES} sawyer trajectories filmed by {len(TRAIN_CAMERAS)} cameras or by one, "
        "how well does the model reach on the one view, and on views it never saw?",
        (multi, single),
        (Comparison("views_heldout_gain_cm", single.name, multi.name, "heldout", "final_distance_cm", 23.2 - 16.2),
         Comparison("views_seen_gain_cm", single.name, multi.name, "seen", "final_distance_cm", 14.8 - 9.0),
         Comparison("views_heldout_success_gain", multi.name, single.name, "heldout")),
        paper={multi.name: "9.0 cm seen / 16.2 cm held out (real Sawyer, visual foresight)",
               single.name: "14.8 cm seen / 23.2 cm held out"})


def baxter() -> Experiment:
    everyone, sawyer = _others("baxter"), ("sawyer",)
    on_all = finetuned(pretrained(everyone), "baxter", FEW)
    on_sawyer = finetuned(pretrained(sawyer, PRETRAIN_PER_ROBOT * len(everyone)), "baxter", FEW)
    cells = (Cell(f"pretrained on sawyer, fine-tuned on {FEW}", on_sawyer, _seen("baxter")),
             Cell(f"pretrained on all others, fine-tuned on {FEW}", on_all, _seen("baxter")),
             Cell(f"scratch, {FEW}", scratch("baxter", FEW), _seen("baxter")))
    return Experiment(
        "baxter", "Baxter: pretraining on one robot against all",
        f"Fine-tuned on {FEW} baxter trajectories, is a model pretrained on {PRETRAIN_PER_ROBOT * len(everyone)} "
        "sawyer trajectories better or worse than one pretrained on as many from all five other robots?",
        cells, (Comparison("baxter_all_minus_single", cells[1].name, cells[0].name, paper=0.58 - 0.83),
                Comparison("baxter_single_minus_scratch", cells[0].name, cells[2].name, paper=0.83 - 0.33),
                Comparison("baxter_all_minus_scratch", cells[1].name, cells[2].name, paper=0.58 - 0.33)),
        paper=dict(zip((c.name for c in cells), ("83% (Sawyer-pretrained)", "58% (RoboNet-pretrained)", "33%"),
                       strict=True)))


EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (
    viewpoints(),
    transfer("kuka", "kuka", "A new robot from few trajectories: KUKA (kuka)",
             ("40% (pretrained on RoboNet without Kuka, fine-tuned on 400)", "10% (scratch, 400)",
              "30% (scratch, 1,800)"), "kuka_finetune_minus_scratch", (0.40 - 0.10, 0.40 - 0.30)),
    transfer("franka", "panda", "The same for the Franka (panda)",
             ("40%", "20%", "35%"), "franka_finetune_minus_scratch", (0.40 - 0.20, 0.40 - 0.35)),
    baxter(),
)}
