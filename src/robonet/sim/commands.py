"""``robonet collect``: write simulated RoboNet trajectories."""

from __future__ import annotations

import argparse

from robonet.collect.policies import PolicyConfig
from robonet.flags import add_config_flags, config_from_args
from robonet.sim.names import ROBOT_NAMES
from robonet.sizes import size_arg


def _robots(text: str) -> tuple[str, ...]:
    if text.strip() == "all":
        return ROBOT_NAMES
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    unknown = [name for name in names if name not in ROBOT_NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown robot {', '.join(unknown) or repr(text)} "
                                         f"(known: {', '.join(ROBOT_NAMES)}, or all)")
    return names


def _cams(text: str) -> tuple[int, int]:
    low, _, high = text.partition("-")
    try:
        bounds = int(low), int(high or low)
    except ValueError:
        bounds = (0, 0)
    if not 1 <= bounds[0] <= bounds[1] <= 5:
        raise argparse.ArgumentTypeError(f"expected N or MIN-MAX within 1-5, got {text!r}")
    return bounds


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("collect", help="collect simulated trajectories (MuJoCo)")
    p.add_argument("--robots", type=_robots, default="panda", metavar="NAMES",
                   help=f"comma-separated arms ({','.join(ROBOT_NAMES)}) or 'all'; --n of each")
    p.add_argument("--n", type=int, default=10, help="trajectories per robot")
    p.add_argument("--cams", type=_cams, default="1",
                   help="cameras per trajectory: N or MIN-MAX (1-5)")
    p.add_argument("--cameras", choices=("named", "random"), default="named",
                   help="draw viewpoints from the 120 named ones or make free random ones")
    p.add_argument("--img-size", type=size_arg, default="96x128", metavar="HxW", help="frame size")
    p.add_argument("--steps", type=int, default=30, help="actions per trajectory")
    add_config_flags(p, PolicyConfig)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_collect)


def _collect(args: argparse.Namespace) -> int:
    from robonet.sim.collection import collect_dataset

    paths = collect_dataset(args.out, robots=args.robots, n_per_robot=args.n, seed=args.seed,
                            workers=args.workers, cams=args.cams,
                            cameras=args.cameras, image_size=args.img_size, steps=args.steps,
                            policy=config_from_args(PolicyConfig, args),
                            progress=True)
    print(f"{len(paths)} trajectories in {args.out}")
    return 0
