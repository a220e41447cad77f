"""``robonet demo``: the main job end to end on an embedded default, nothing to download.

Collects trajectories in the simulated lab (six robots), catalogs them, saves a GIF of one,
trains the ``tiny`` video model briefly, evaluates it against copy-last-frame, and ends
with pushing tasks planned by designated-pixel visual MPC: one per robot with the video model
that ships in the package, ``robonet.models.pretrained("push-hybrid")`` (a video model whose
designated object moves as object models say, through one more warp; docs/models.md, round
34), with a GIF of what it foresees; then 30 with the ensemble of those object models alone,
``"push-object-ensemble"``, which is cheap enough for all 30.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

from robonet.catalog.catalog import Catalog
from robonet.catalog.commands import print_summary
from robonet.errors import RoboNetError
from robonet.format.hdf5 import TrajectoryFile
from robonet.media import save_frames
from robonet.sim.names import ROBOT_NAMES

PUSH_MODEL = "push-hybrid"
OBJECT_MODEL = "push-object-ensemble"
FORESEEN_AFTER = 6  # decisions before the plan whose foresight the demo shows: by then the tool is at the object


def run_demo(out: Path, n_per_robot: int, train_steps: int, seed: int = 0) -> None:
    from robonet.data.splits import split
    from robonet.sim import collect_dataset
    from robonet.train import TrainConfig, train
    from robonet.train.evaluate import evaluate, format_table

    data = out / "data"
    if data.exists():
        shutil.rmtree(data)
    print(f"[1/6] collecting {n_per_robot} trajectories per robot ({', '.join(ROBOT_NAMES)}) into {data}")
    paths = collect_dataset(data, robots=ROBOT_NAMES, n_per_robot=n_per_robot, seed=seed, workers=2, cams=1,
                            image_size=(96, 128), steps=30, progress=True)
    print("[2/6] building the catalog")
    cat = Catalog.build(data)
    print_summary(cat)
    with TrajectoryFile(paths[0]) as f:
        gif = save_frames(f.frames(0), out / "trajectory.gif")
    print(f"wrote {gif}")
    print(f"[3/6] training the tiny video model for {train_steps} steps")
    run = out / "run"
    if run.exists():
        shutil.rmtree(run)
    config = TrainConfig(data=str(data), out=str(run), model="tiny", steps=train_steps, batch_size=8,
                         val_every=max(train_steps // 4, 1), checkpoint_every=train_steps, gif_every=train_steps,
                         cache=True, schedule_k=30.0, seed=seed)
    ckpt = train(config)
    # A small collection can leave the test split empty; then the other held-out split, named.
    held_out = next((name for name in ("test", "val") if len(split(cat, seed=seed)[name])), None)
    if held_out is None:
        raise RoboNetError(f"{data}: no held-out trajectory among {len(cat)}; collect more (--n-per-robot)")
    print(f"[4/6] evaluating on the held-out {held_out} split")
    result = evaluate(ckpt, split=held_out, out=out)
    print(format_table(result))
    print(f"wrote {out / f'eval_{held_out}.gif'} (ground truth | prediction) and {out / f'eval_{held_out}.json'}")
    # A few hundred steps of tiny cannot push: the planner uses the models that ship, trained by
    # benchmarks/bench_train.py and bench_object_seeds.py (their cards say on what), each on the
    # camera it was trained with.
    push_with_video_model(out, seed)
    push_objects(out / "push_object", seed)


def push_with_video_model(out: Path, seed: int) -> list:
    """The first seeded pushing task of each robot planned with the shipped hybrid video model,
    with the planner and cost its object models' card was measured with; then what the model
    foresees of its first plan on the first task, against what the simulator does with it."""
    from robonet.control.foresight import foresee
    from robonet.control.learned import planner_step
    from robonet.control.policies.push import PushPolicySpec
    from robonet.control.push_benchmark import push_episode
    from robonet.control.push_config import ControlBenchConfig, push_planner
    from robonet.control.tasks.push import PushTask
    from robonet.models.shipped import card, card_camera, pretrained_path

    info, path = card(PUSH_MODEL), str(pretrained_path(PUSH_MODEL))
    camera = card_camera(info)
    print(f"[5/6] pushing an object to its goal on the first seeded task of each robot, planning with the shipped "
          f"{PUSH_MODEL!r} video model (camera {camera}): its frames are a video model's, and its designated object "
          f"moves as the {OBJECT_MODEL!r} object models say, through one more warp of the frame")
    spec = PushPolicySpec("learned", push_planner(step=planner_step(path, None), seed=seed), ckpt=path,
                          **info.get("planner", {}))
    results = []
    for robot in ControlBenchConfig().robots:
        task = PushTask(robot, 0, seed, camera=camera)
        result = push_episode(task, spec, steps=15, gif=out / f"push_{task.name}.gif")
        results.append(result)
        print(f"{task.name}: object {result.initial_distance * 100:.1f} cm from its goal at the start, "
              f"{result.final_distance * 100:.1f} cm at the end (success within {task.radius * 100:.0f} cm: "
              f"{'yes' if result.success else 'no'}); {result.replan_seconds:.2f} s per replanning step")
    print(f"wrote {out}/push_*.gif (goal green, object blue, the model's belief red, its plan yellow)")
    seen = foresee(PushTask(ControlBenchConfig().robots[0], 0, seed, camera=camera), spec, out / "foresight.gif",
                   after=FORESEEN_AFTER)
    moved = float(np.linalg.norm(seen.true_px[-1] - seen.start_px))
    print(f"wrote {seen.gif}: the model's plan on {seen.task} after {FORESEEN_AFTER} steps, executed (left) and "
          f"foreseen (right); over its {len(seen.error_px)} steps the object moved {moved:.1f} px and the model's "
          f"pixel ended {seen.error_px[-1]:.1f} px from it")
    return results


def push_objects(out: Path, seed: int, per_robot: int = 10) -> dict:
    """The benchmark's seeded pushing tasks (``per_robot`` for each robot) planned with the
    shipped object models' ensemble, whose planner is cheap enough for all 30: the planner and
    cost its card's row was measured with."""
    from robonet.control.learned import planner_step
    from robonet.control.push_benchmark import format_report, run_control_benchmark
    from robonet.control.push_config import ControlBenchConfig, push_planner
    from robonet.models.shipped import card, card_camera, pretrained_path

    info, path = card(OBJECT_MODEL), str(pretrained_path(OBJECT_MODEL))
    scores = info.get("scores", {})
    cfg = ControlBenchConfig(per_robot=per_robot, seed=seed, policies=("learned",), ckpt=path,
                             learned=push_planner(step=planner_step(path, None)), camera=card_camera(info),
                             out=str(out), **info.get("planner", {}))  # the card's cost weights, by field name
    models = info.get("models", 1)
    print(f"[6/6] the same kind of task, {per_robot} per robot, planned with the shipped {OBJECT_MODEL!r}, "
          f"{models} object models whose mean cost ranks the plans: they predict the object's motion in place of "
          f"the video model's pixel transport (camera {cfg.camera})")
    report = run_control_benchmark(cfg)
    print(format_report(report))
    if scores:
        alone = (f" (each model alone: {scores['alone_learned_success']:.0%} on average)"
                 if "alone_learned_success" in scores else "")
        print(f"its card's row: {scores['learned_success']:.0%} of {scores['learned_tasks']} tasks{alone}, the "
              f"simulator oracle {scores['oracle_success']:.0%} of {scores['oracle_tasks']} with the same planner and "
              "cost (docs/models.md, rounds 31 and 35)")
    print(f"wrote {out / 'gifs'} (one GIF per task) and {out / 'control.json'}")
    return report


def _demo(args: argparse.Namespace) -> int:
    run_demo(Path(args.out), args.n_per_robot, args.train_steps, args.seed)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the main job end to end on embedded data")
    p.add_argument("--out", default="demo_out")
    p.add_argument("--n-per-robot", type=int, default=8, help="trajectories per simulated robot")
    p.add_argument("--train-steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_demo)
