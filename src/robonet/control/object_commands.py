"""``robonet object collect`` and ``robonet object train``: the pushing planner's object model,
from simulator samples (:mod:`robonet.control.motion_data`) to a checkpoint the planner
loads like a video model's (``robonet bench push --learned-policies learned --ckpt OUT/last.pt``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from robonet.control.push_config import LEARNED, MOTION_DATA_SEED, PUSH_STEP
from robonet.errors import ConfigError
from robonet.flags import known_names
from robonet.models.configs import ObjectMotionConfig
from robonet.sim.names import robot_list


def _camera(text: str) -> str:
    """One named camera; argparse's one-line error for any other."""
    from robonet.sim.cameras import NAMED_CAMERAS

    names = known_names(text, NAMED_CAMERAS, "camera", "one of robonet.sim.cameras.NAMED_CAMERAS")
    if len(names) != 1:
        raise argparse.ArgumentTypeError(f"one camera, got {text!r}")
    return names[0]


def _collect(args: argparse.Namespace) -> int:
    from robonet.control.learned import planner_step
    from robonet.control.motion_data import collect_motion_samples
    from robonet.control.push_config import push_planner
    from robonet.data.object_samples import load_folders

    if args.per_robot < 1:
        raise ConfigError(f"--per-robot must be at least 1, got {args.per_robot}")
    if args.steps < 1:
        raise ConfigError(f"--steps must be at least 1, got {args.steps}")
    step = planner_step(args.ckpt, args.planner_step)  # with --ckpt, the step its model records
    samples = collect_motion_samples(args.out, args.robots, args.per_robot, push_planner(step=step),
                                     seed=args.seed, camera=args.camera, workers=args.workers, ckpt=args.ckpt,
                                     policy=args.policy, steps=args.steps, push_weight=args.push_weight,
                                     push_path_weight=args.push_path_weight)
    moved = samples.moved()
    print(f"{len(samples)} samples from {len(set(samples.group.tolist()))} starts in {args.out}; "
          f"the object moved in {moved.mean():.0%}")
    # What training reads of the folder, to compare with a collection made alike elsewhere.
    print(f"the folder's samples: digest {load_folders([args.out]).digest()[:16]}")
    return 0


def _train(args: argparse.Namespace) -> int:
    from robonet.data.object_samples import load_folders
    from robonet.train.object_motion import ObjectTrainConfig, train_object_model

    config = ObjectMotionConfig(hidden=args.hidden, layers=args.layers, planner_step=args.planner_step)
    train = ObjectTrainConfig(steps=args.steps, batch_size=args.batch_size, lr=args.lr, seed=args.seed,
                              teacher_forcing=not args.open_loop)
    samples = load_folders(args.samples)
    _, val = train_object_model(samples, args.out, config, train)
    print(f"validation, last step: pushed objects off by {val['pushed_error_px']:.2f} px (median; they moved "
          f"{val['pushed_copy_px']:.2f}), still ones moved {val['still_error_px']:.2f} px")
    print(f"checkpoint: {Path(args.out) / 'last.pt'}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("object", help="the pushing planner's object model: collect simulator samples, train")
    actions = p.add_subparsers(dest="object_command", required=True, metavar="ACTION")
    c = actions.add_parser("collect", help="samples of the oracle planner's first decisions (no video)")
    c.add_argument("--out", required=True, help="folder of motion_*.npz files (resumes)")
    c.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx")
    c.add_argument("--per-robot", type=int, default=120, help="pushing starts per robot")
    c.add_argument("--seed", type=int, default=MOTION_DATA_SEED, help="task seed of the starts (the benchmark's is 0)")
    c.add_argument("--camera", type=_camera, default="workspace-top")
    c.add_argument("--ckpt", default=None, help="an object model (or comma-separated ensemble): label its "
                   "planner's own episodes instead of the oracle's first decisions")
    c.add_argument("--policy", choices=LEARNED, default="learned", help="with --ckpt: the learned planner to run")
    c.add_argument("--steps", type=int, default=15, help="with --ckpt: decisions per episode")
    c.add_argument("--push-weight", type=float, default=0.0,
                   help="with --ckpt: the planner's cost, this many times the tool's distance from the push point "
                        "at the plan's end (the benchmark's learned rows: 1)")
    c.add_argument("--push-path-weight", type=float, default=0.0,
                   help="with --ckpt: ... and this many times its mean over the plan's steps (the benchmark's: 3)")
    c.add_argument("--planner-step", type=float, default=None,
                   help=f"the planner's largest step in x and y, metres (default: with --ckpt, the one its model "
                        f"records, else {PUSH_STEP})")
    c.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    c.set_defaults(func=_collect)
    t = actions.add_parser("train", help="train an object model on collected samples")
    t.add_argument("--samples", required=True, nargs="+", help="folders robonet object collect wrote")
    t.add_argument("--out", required=True, help="run folder: OUT/last.pt (resumes)")
    t.add_argument("--steps", type=int, default=4000)
    t.add_argument("--batch-size", type=int, default=256)
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--hidden", type=int, default=256)
    t.add_argument("--layers", type=int, default=3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--open-loop", action="store_true",
                   help="train each step from the model's own rollout instead of the true track (the recipe "
                        "before round 35, docs/models.md)")
    t.add_argument("--planner-step", type=float, default=ObjectMotionConfig.planner_step,
                   help="recorded in the model: its pushing planner's largest step in x and y unless told "
                        "otherwise, metres")
    t.set_defaults(func=_train)
