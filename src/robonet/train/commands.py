"""``robonet train``, ``robonet finetune`` and ``robonet evaluate``."""

from __future__ import annotations

import argparse
import dataclasses

from robonet.models.losses import LOSSES
from robonet.sizes import size_arg
from robonet.train.config import TrainConfig


def _add_run_options(p: argparse.ArgumentParser) -> None:
    defaults = TrainConfig()
    p.add_argument("--data", required=True, help="collection directory or fsspec URL")
    p.add_argument("--where", default=None, help="catalog query, e.g. \"robot != 'kuka'\"")
    p.add_argument("--out", default=defaults.out)
    p.add_argument("--steps", type=int, default=defaults.steps)
    p.add_argument("--batch-size", type=int, default=defaults.batch_size)
    p.add_argument("--lr", type=float, default=defaults.lr)
    p.add_argument("--loss", choices=sorted(LOSSES), default=defaults.loss)
    p.add_argument("--track-weight", type=float, default=defaults.track_weight,
                   help="weight per pixel of designated-pixel error, on files with simulator tracks")
    p.add_argument("--object-track-weight", type=float, default=defaults.object_track_weight,
                   help="the objects' points against the tool's in that error")
    p.add_argument("--precision", choices=["auto", "bf16", "fp32"], default=defaults.precision,
                   help="auto: bf16 where the CPU has native bf16 (AMX, AVX-512 BF16), else fp32")
    p.add_argument("--load-t", type=int, default=defaults.load_T, dest="load_T")
    p.add_argument("--img-size", type=size_arg, default="48x64", metavar="HxW", help="frame size")
    p.add_argument("--adim", type=int, default=defaults.target_adim, dest="target_adim")
    p.add_argument("--use-state", action="store_true")
    p.add_argument("--balance-by", default="robot", help="comma-separated catalog columns")
    p.add_argument("--val-every", type=int, default=defaults.val_every)
    p.add_argument("--checkpoint-every", type=int, default=defaults.checkpoint_every)
    p.add_argument("--gif-every", type=int, default=defaults.gif_every)
    p.add_argument("--schedule-k", type=float, default=defaults.schedule_k)
    p.add_argument("--workers", type=int, default=0, dest="num_workers")
    p.add_argument("--cache", action="store_true", help="build/use the decoded-frame cache")
    p.add_argument("--minutes", type=float, default=None, dest="budget_minutes",
                   help="stop after this much training time (the schedules are stretched over it); "
                        "--steps is then an upper bound")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-resume", action="store_true", help="start over even if OUT/last.pt exists")


def _config(args: argparse.Namespace, **extra: object) -> TrainConfig:
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    values = {k: v for k, v in vars(args).items() if k in names}
    values["balance_by"] = [c.strip() for c in args.balance_by.split(",") if c.strip()]
    return TrainConfig(**{**values, **extra})


def _train(args: argparse.Namespace) -> int:
    from robonet.train.loop import train

    path = train(_config(args, model=args.model), resume=not args.no_resume)
    print(f"checkpoint: {path}")
    return 0


def _finetune(args: argparse.Namespace) -> int:
    from robonet.train.loop import train

    path = train(_config(args), init_from=args.init_from, resume=not args.no_resume)
    print(f"checkpoint: {path}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from robonet.train.evaluate import evaluate, format_table

    result = evaluate(args.ckpt, data=args.data, split=args.split, where=args.where, out=args.out,
                      max_batches=args.max_batches)
    print(format_table(result))
    print(f"{result['clips']} clips of the {args.split} split; {result['lpips']}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a video prediction model on a catalog selection")
    _add_run_options(p)
    p.add_argument("--model", default="base", help="model config name (robonet model list)")
    p.set_defaults(func=_train)

    p = sub.add_parser("finetune", help="continue training a checkpoint on new data")
    _add_run_options(p)
    p.add_argument("--ckpt", required=True, dest="init_from", help="checkpoint to start from")
    p.set_defaults(func=_finetune)

    p = sub.add_parser("evaluate", help="PSNR/SSIM per predicted step against copy-last-frame")
    p.add_argument("--ckpt", required=True)
    p.add_argument("--data", default=None, help="collection (default: the checkpoint's)")
    p.add_argument("--split", default="test", choices=["train", "val", "test"])
    p.add_argument("--where", default=None)
    p.add_argument("--out", default=None)
    p.add_argument("--max-batches", type=int, default=None)
    p.set_defaults(func=_evaluate)
