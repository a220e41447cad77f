"""``robonet bench push``: designated-pixel pushing with random, oracle and learned planners.

Its options are :class:`~robonet.control.push_config.ControlBenchConfig`'s fields; the two
planners' sizes and steps are the six below, their defaults the config's default planners."""

from __future__ import annotations

import argparse
import dataclasses

from robonet.control.push_config import PUSH_STEP, ControlBenchConfig, push_planner
from robonet.flags import add_config_flags, config_from_args

_PLANNERS = ("oracle", "learned")


def _run(args: argparse.Namespace) -> int:
    from robonet.control.learned import planner_step
    from robonet.control.push_benchmark import format_report, run_control_benchmark

    steps = {"oracle": args.oracle_step, "learned": planner_step(args.ckpt, args.learned_step)}
    planners = {name: push_planner(getattr(args, f"{name}_samples"), args.horizon, args.iterations, args.seed,
                                   steps[name])
                for name in _PLANNERS}
    cfg = dataclasses.replace(config_from_args(ControlBenchConfig, args), **planners)
    report = run_control_benchmark(cfg)
    print(format_report(report))
    print(f"wrote {cfg.out}/control.json and one GIF per episode in {cfg.out}/gifs")
    return 0


def register(benches: argparse._SubParsersAction) -> None:
    p = benches.add_parser("push", help="object pushing by visual MPC: random / oracle / learned",
                           formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_config_flags(p, ControlBenchConfig, skip=_PLANNERS)
    default = ControlBenchConfig()
    p.add_argument("--horizon", type=int, default=default.learned.horizon, help="planned actions ahead")
    p.add_argument("--iterations", type=int, default=default.learned.iterations, help="CEM iterations per step")
    for name in _PLANNERS:
        p.add_argument(f"--{name}-samples", type=int, default=getattr(default, name).samples,
                       help=f"action sequences the {name} planner samples per iteration")
    p.add_argument("--oracle-step", type=float, default=PUSH_STEP,
                   help="the oracle planner's largest step in x and y, metres")
    p.add_argument("--learned-step", type=float, default=None,
                   help="the learned planner's largest step in x and y, metres; unset, the one an object "
                        f"model records, else {PUSH_STEP}")
    p.set_defaults(func=_run)
