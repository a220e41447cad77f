"""Goal-image reaching with the inverse model in the simulated lab, beside random and oracle.

Run: python benchmarks/bench_reach.py [--n-per-robot 300] [--minutes 12] [--tasks 10] [--threads 1]

Collects seeded exploration data of the robots filmed by five named cameras (never the
held-out one) in the plain reaching lab (one fixed dressing of the table, no distractor
objects; ``--scene random`` for the full randomisation), trains the inverse model for a
fixed CPU budget with `robonet train`'s loop,
times training steps of the inverse and the `base` video model on the same data, then runs
the reaching tasks: random actions, the oracle (a straight line to the goal from the true
pose) and the model on seen views and on the held-out view. Writes
benchmarks/results/reach.json, docs/benchmarks/reach.md (+ png) and GIFs of a few episodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import torch
from common import DOCS, bar_chart, markdown_table, suffixed, write_results

from robonet.catalog import Catalog
from robonet.control.reach_benchmark import evaluate_reaching, format_rows
from robonet.control.reach_data import collect_training_data
from robonet.control.tasks.reach import HELDOUT_CAMERA, TRAIN_CAMERAS, ReachConfig
from robonet.data import FrameCache
from robonet.sim.names import SCENES, robot_list
from robonet.train import TrainConfig, checkpoint, train


def throughput(data: Path, out: Path, model: str, batch_size: int, steps: int) -> float:
    """Training samples per second of ``model`` on ``data``: a run of ``steps`` less a run of one
    (which pays the set-up: catalog, datasets, model, first-step allocation), both after a
    discarded run of one that pays the process's one-time costs (imports, lazy initialisation);
    without it the one-step run was the slower and the figure came out several times too high."""
    def run(n: int, name: str) -> float:
        cfg = TrainConfig(data=str(data), out=str(out / name), model=model, steps=n, batch_size=batch_size,
                          val_every=10**9, checkpoint_every=10**9, gif_every=10**9, cache=True)
        start = time.perf_counter()
        train(cfg, resume=False)
        return time.perf_counter() - start

    run(1, f"{model}-first")
    warm = run(1, f"{model}-warm")
    return (steps - 1) * batch_size / max(run(steps, f"{model}-timed") - warm, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=robot_list, default="sawyer,widowx")
    parser.add_argument("--n-per-robot", type=int, default=300)
    parser.add_argument("--minutes", type=float, default=12.0, help="training budget of the inverse model")
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--tasks", type=int, default=10, help="reaching tasks per robot (and per view)")
    parser.add_argument("--scene", choices=SCENES, default="plain", help="the lab's scenes, for data and tasks alike")
    parser.add_argument("--workers", type=int, default=1, help="processes for collection and the frame cache")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    robots = list(args.robots)
    root = Path(tempfile.gettempdir()) / f"robonet-bench-reach-{'-'.join(robots)}-{args.n_per_robot}-{args.scene}"
    t0 = time.time()
    collect_training_data(root / "data", robots, args.n_per_robot, TRAIN_CAMERAS, seed=0, workers=args.workers,
                          scene=args.scene)
    collect_s = time.time() - t0
    FrameCache.build(Catalog.build(root / "data", workers=args.workers), (48, 64), workers=args.workers)
    # The video model's steps cost about a hundred times the inverse model's: fewer of them.
    speed = {name: throughput(root / "data", root / "speed", name, args.batch_size, steps)
             for name, steps in (("inverse", 101), ("base", 4))}
    cfg = TrainConfig(data=str(root / "data"), out=str(root / "inverse"), model="inverse", steps=10**7,
                      batch_size=args.batch_size, lr=args.lr, budget_minutes=args.minutes, val_every=1000,
                      checkpoint_every=1000, gif_every=10**9, cache=True)
    t1 = time.time()
    ckpt = train(cfg, resume=False)
    train_s = time.time() - t1
    model, state = checkpoint.load_model(ckpt)
    config = ReachConfig(scene=args.scene)
    t2 = time.time()
    rows = evaluate_reaching(model, robots, args.tasks, config=config, gif_dir=DOCS / suffixed("reach_gifs"),
                             gifs_per_row=1)
    episodes_s = time.time() - t2
    print(format_rows(rows))

    def success(policy: str, view: str) -> float:
        return next(r["success"] for r in rows if (r["policy"], r["view"], r["robot"]) == (policy, view, "all"))

    summary = {"model_success_seen": success("model", "seen"),
               "model_success_heldout_view": success("model", "heldout"),
               "random_success": success("random", "seen"), "oracle_success": success("oracle", "seen"),
               "inverse_train_samples_per_s": speed["inverse"], "video_base_train_samples_per_s": speed["base"],
               "train_steps": int(state["step"]), "tasks_per_robot": args.tasks, "robots": robots}
    detail = {"rows": rows, "reach_config": dataclasses.asdict(config),
              "train_cameras": list(TRAIN_CAMERAS), "heldout_camera": HELDOUT_CAMERA,
              "trajectories": len(robots) * args.n_per_robot, "collect_s": collect_s, "train_s": train_s,
              "episodes_s": episodes_s, "batch_size": args.batch_size, "threads": args.threads}
    table = markdown_table(["policy", "view", "robot", "episodes", "success", "final distance (cm)", "s.e."],
                           [[r["policy"], r["view"], r["robot"], r["tasks"], r["success"], r["final_distance_cm"],
                             r["final_distance_se_cm"]] for r in rows])
    table += "\n\n" + markdown_table(["model", f"training samples/s (batch {args.batch_size})"],
                                     [["inverse", speed["inverse"]], ["video base", speed["base"]]])
    scene = ("the plain reaching lab: one fixed dressing of table, walls and lights, no distractor objects, "
             "in the data and the tasks alike" if args.scene == "plain" else "fully randomised scenes")
    collected = "reused from an earlier run of the same command" if collect_s < 5 else f"collected in {collect_s:.0f} s"
    notes = (f"{len(robots) * args.n_per_robot} exploration trajectories ({', '.join(robots)}; 30 steps; 48x64; "
             f"cameras {', '.join(TRAIN_CAMERAS)}; {scene}), "
             f"{collected}"
             "; the inverse model "
             f"(float32, {args.threads} torch thread(s), lr {args.lr:g}) trained "
             f"{state['step']} steps of batch {args.batch_size} in {train_s / 60:.1f} min. "
             f"Each task: a seeded scene, start and goal pose (at least {config.min_distance} m apart); "
             f"{config.steps} actions (the model's first {config.context_steps} small random ones); "
             f"success = end effector within {config.radius} m of the goal position at the end; "
             f"oracle and model move at most {config.max_step} m per step. The held-out view ({HELDOUT_CAMERA}) "
             "runs the seen-view tasks' scenes, starts and goals. GIFs (current | goal): docs/benchmarks/reach_gifs/.")
    groups = [f"{r['policy']} {r['view']}" for r in rows if r["robot"] == "all"]
    bar_chart("reach", groups, {robot: [r["success"] for r in rows if r["robot"] == robot]
                                for robot in [*robots, "all"]}, "success rate")
    write_results("reach", summary, detail, table, notes)


if __name__ == "__main__":
    main()
