"""``robonet bench reach``: goal-image reaching with random, oracle and inverse-model policies."""

from __future__ import annotations

import argparse
import dataclasses

from robonet.flags import comma_list
from robonet.sim.names import robot_list


def _run(args: argparse.Namespace) -> int:
    import torch

    from robonet.control.reach_benchmark import evaluate_reaching, format_rows
    from robonet.control.tasks.reach import HELDOUT_CAMERA, TRAIN_CAMERAS, ReachConfig
    from robonet.train import checkpoint

    torch.set_num_threads(args.threads)
    model = None
    if args.ckpt:
        model, state = checkpoint.load_model(args.ckpt)
        if checkpoint.kind(state) != "inverse":
            raise SystemExit(f"{args.ckpt}: a {checkpoint.kind(state)} model, not an inverse model")
    # Unset options keep ReachConfig's defaults (importing it here keeps `robonet --help` fast).
    names = {f.name for f in dataclasses.fields(ReachConfig)}
    given = {k: v for k, v in vars(args).items() if k in names and v is not None}
    if model is not None:
        given["image_size"] = tuple(model.config.image_size)
    config = ReachConfig(**given)
    rows = evaluate_reaching(model, args.robots, args.tasks, seen_cameras=args.seen_cams or TRAIN_CAMERAS,
                             heldout_camera=args.heldout_cam or HELDOUT_CAMERA, config=config, seed=args.seed,
                             gif_dir=args.gifs)
    print(format_rows(rows))
    print(f"success: end effector within {config.radius} m of the goal after {config.steps} steps")
    return 0


def register(benches: argparse._SubParsersAction) -> None:
    p = benches.add_parser("reach", help="goal-image reaching: random / oracle / inverse model, seen and held-out view")
    p.add_argument("--ckpt", default=None, help="inverse model checkpoint (without: random and oracle rows only)")
    p.add_argument("--robots", type=robot_list, default="sawyer,widowx", help="comma-separated simulated robots")
    p.add_argument("--tasks", type=int, default=10, help="tasks per robot")
    p.add_argument("--steps", type=int, default=None, help="actions per episode (default 15)")
    p.add_argument("--radius", type=float, default=None, help="success radius in metres (default 0.05)")
    p.add_argument("--max-step", type=float, default=None, dest="max_step",
                   help="xyz metres per step, at most (default 0.05)")
    p.add_argument("--seen-cams", type=comma_list, default=None,
                   help="named cameras of the training data (comma-separated)")
    p.add_argument("--heldout-cam", default=None, help="a named camera the model never saw")
    p.add_argument("--scene", choices=("plain", "random"), default=None,
                   help="plain: one fixed dressing, no distractors (default; what bench_reach trains on); "
                        "random: the collection's full scene randomisation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--gifs", default=None, help="folder for a few episodes' GIFs (current | goal)")
    p.add_argument("--threads", type=int, default=1)
    p.set_defaults(func=_run)
