"""``robonet train``, ``robonet finetune`` and ``robonet evaluate``."""

from __future__ import annotations

import argparse

from robonet.flags import add_config_flags, config_from_args
from robonet.train.config import TrainConfig


def _add_run_options(p: argparse.ArgumentParser, *, model: bool) -> None:
    skip = () if model else ("model",)  # a fine-tune's model is its checkpoint's
    add_config_flags(p, TrainConfig, skip=skip, required=("data",))
    p.add_argument("--no-resume", action="store_true", help="start over even if OUT/last.pt exists")


def _train(args: argparse.Namespace) -> int:
    from robonet.train.loop import train

    path = train(config_from_args(TrainConfig, args), resume=not args.no_resume)
    print(f"checkpoint: {path}")
    return 0


def _finetune(args: argparse.Namespace) -> int:
    from robonet.train.loop import train

    path = train(config_from_args(TrainConfig, args), init_from=args.init_from, resume=not args.no_resume)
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
    _add_run_options(p, model=True)
    p.set_defaults(func=_train)

    p = sub.add_parser("finetune", help="continue training a checkpoint on new data")
    _add_run_options(p, model=False)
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
