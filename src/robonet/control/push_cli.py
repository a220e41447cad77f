"""``robonet bench push``: designated-pixel pushing with random, oracle and learned planners."""

from __future__ import annotations

import argparse

from robonet.flags import comma_list
from robonet.sim.names import robot_list


def _run(args: argparse.Namespace) -> int:
    from robonet.control.push_benchmark import ControlBenchConfig, format_report, push_planner, run_control_benchmark

    cfg = ControlBenchConfig(
        robots=args.robots, per_robot=args.tasks, seed=args.seed, steps=args.steps,
        policies=tuple(args.policies), ckpt=args.ckpt,
        oracle=push_planner(args.oracle_samples, args.horizon, args.iterations, args.seed),
        learned=push_planner(args.learned_samples, args.horizon, args.iterations, args.seed),
        precision=args.precision, goal_distance=args.goal_cm / 100, radius=args.radius_cm / 100,
        workers=args.workers, out=args.out)
    report = run_control_benchmark(cfg)
    print(format_report(report))
    print(f"wrote {cfg.out}/control.json and one GIF per episode in {cfg.out}/gifs")
    return 0


def register(benches: argparse._SubParsersAction) -> None:
    p = benches.add_parser("push", help="object pushing by visual MPC: random / oracle / learned")
    p.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx", help="comma-separated simulated robots")
    p.add_argument("--tasks", type=int, default=10, help="seeded tasks per robot")
    p.add_argument("--policies", type=comma_list, default="random,oracle,learned",
                   help="random, oracle (the simulator as the planner's model), learned (the video model, the "
                        "object's pixel carried by its own predictions) and learned-tracked (re-read every step)")
    p.add_argument("--ckpt", default=None, help="video-model checkpoint for the learned planner")
    p.add_argument("--steps", type=int, default=15, help="actions per episode")
    p.add_argument("--horizon", type=int, default=8)
    p.add_argument("--iterations", type=int, default=3)
    p.add_argument("--oracle-samples", type=int, default=60)
    p.add_argument("--learned-samples", type=int, default=60)
    p.add_argument("--precision", choices=["auto", "bf16", "fp32"], default="auto")
    p.add_argument("--goal-cm", type=float, default=12.0, help="distance from the object to its goal")
    p.add_argument("--radius-cm", type=float, default=5.0, help="success radius around the goal")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="bench_control")
    p.set_defaults(func=_run)
