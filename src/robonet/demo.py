"""``robonet demo``: the main job end to end on an embedded default, nothing to download.

Collects trajectories in the simulated lab (six robots), catalogs them, saves a GIF of one,
trains the ``tiny`` video model briefly, evaluates it against copy-last-frame, and ends
with one pushing task planned (designated-pixel visual MPC) twice: with the video model that
ships in the package, ``robonet.models.pretrained("push-base")``, then 30 such tasks with the
ensemble of object models that ships beside it, ``"push-object-ensemble"``, which predicts the
object's motion in place of the video model's pixel transport (docs/models.md, rounds 20-31).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from robonet.catalog.catalog import Catalog
from robonet.catalog.commands import print_summary
from robonet.errors import RoboNetError
from robonet.format.hdf5 import TrajectoryFile
from robonet.media import save_frames
from robonet.sim.names import ROBOT_NAMES

PUSH_MODEL = "push-base"
OBJECT_MODEL = "push-object-ensemble"


def run_demo(out: Path, n_per_robot: int, train_steps: int, seed: int = 0) -> None:
    from robonet.control.policies.push import PushPolicySpec
    from robonet.control.push_benchmark import push_episode
    from robonet.control.push_config import push_planner
    from robonet.control.tasks.push import PushTask
    from robonet.data.splits import split
    from robonet.models.shipped import card, card_camera, pretrained_path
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
    info = card(PUSH_MODEL)
    camera = card_camera(info)
    print(f"[5/6] pushing an object to a goal by planning with the shipped {PUSH_MODEL!r} video model "
          f"(trained on {', '.join(info.get('robots', []))}{f', camera {camera}' if camera else ''})")
    task = PushTask("panda", 0, seed, camera=camera)
    planner = push_planner(samples=100, horizon=8, iterations=2, seed=seed)
    result = push_episode(task, PushPolicySpec("learned", planner, ckpt=str(pretrained_path(PUSH_MODEL))),
                          steps=15, gif=out / "push.gif")
    print(f"{task.name}: object {result.initial_distance * 100:.1f} cm from its goal at the start, "
          f"{result.final_distance * 100:.1f} cm at the end (success within {task.radius * 100:.0f} cm: "
          f"{'yes' if result.success else 'no'}); {result.replan_seconds:.2f} s per replanning step")
    print(f"wrote {result.gif} (goal green, object blue, the model's belief red, its plan yellow)")
    print("how often it succeeds over 30 seeded tasks, against the simulator oracle and random actions: "
          "docs/benchmarks/planning.md")
    push_objects(out / "push_object", seed)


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
              "cost (docs/models.md, round 31)")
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
