"""``robonet model info CONFIG`` and ``robonet model list``: what each model config costs;
``robonet model ensemble CKPT... --out FILE``: several trained models kept as one file;
``robonet model hybrid --video CKPT --objects CKPT --out FILE``: a video model whose designated
objects move as object models say."""

from __future__ import annotations

import argparse
import importlib.util
import shlex
from pathlib import Path

from robonet.models.choices import OBJECT_RADIUS
from robonet.models.configs import config_names, get_config, kind_of_config
from robonet.models.exceptions import ModelError

# Without the torch extra the ``robonet`` command simply has no ``model`` subcommand.
if importlib.util.find_spec("torch") is None:
    raise ImportError("robonet model needs the torch extra", name="torch")


def _info(args: argparse.Namespace) -> int:
    # Imported here, not at the top: every ``robonet`` command imports this module.
    from robonet.models.complexity import count_params, macs_per_action, macs_per_frame
    from robonet.models.loading import build

    config = get_config(args.config)
    model = build(config)
    h, w = config.image_size
    kind = kind_of_config(config)
    print(f"config:           {config.name} ({kind} model)")
    if kind == "object":
        print(f"image:            {h}x{w}x{config.image_channels}, a {config.glimpse}x{config.glimpse} glimpse "
              "of the object")
        print(f"step network:     {config.layers} x {config.hidden} (the tool's footprints in, the object's step out)")
        print(f"parameters:       {count_params(model):,}")
        return 0
    print(f"channels:         {', '.join(map(str, config.channels))}")
    print(f"image:            {h}x{w}x{config.image_channels} (H x W x C)")
    print(f"context frames:   {config.context_frames}")
    if kind == "inverse":
        print(f"action dim:       {config.action_dim}")
        print(f"parameters:       {count_params(model):,}")
        print(f"MACs/action:      {macs_per_action(model):,} (multiply-adds per predicted action)")
        return 0
    print(f"action/state dim: {config.action_dim}/{config.state_dim}"
          f" (states {'used' if config.use_state else 'unused'}, tool footprints "
          f"{'read' if config.tool_points else 'unread'})")
    print(f"sources:          {config.num_sources} (CDNA kernels: {config.num_cdna})")
    print(f"flow from:        {', '.join(f'1/{s}' for s in sorted(config.flow_scales, reverse=True))} resolution")
    print(f"parameters:       {count_params(model):,}")
    macs = macs_per_frame(model)
    print(f"MACs/frame:       {macs:,} (multiply-adds per predicted {h}x{w} frame)")
    print(f"FLOPs/frame:      {2 * macs:,}")
    return 0


def _list(args: argparse.Namespace) -> int:
    for name in config_names():
        print(f"{name:<12} {kind_of_config(get_config(name))}")
    return 0


def _ensemble(args: argparse.Namespace) -> int:
    from robonet.models.ensemble import ModelEnsemble
    from robonet.models.loading import kind_of, load_model
    from robonet.models.shipped import write_pretrained

    models, cameras = [], set()
    for path in args.ckpts:  # each refused in one line if it is not a model; an ensemble's file gives its models
        model, state = load_model(path)
        models += list(model.members) if isinstance(model, ModelEnsemble) else [model]
        # A camera the members' cards agree on (shipped models have cards; training checkpoints none).
        cameras.add(tuple((state.get("card") or {}).get("cameras") or ()))
    if len(models) < 2:
        raise ModelError(f"an ensemble needs at least two models, got {len(models)}")
    ModelEnsemble(models)  # of one kind and frame size
    out = Path(args.out)
    if out.is_dir():
        raise ModelError(f"--out {out}: a folder; name the ensemble's file")
    info = {"name": out.stem, "kind": kind_of(models[0]), "models": len(models),
            "command": shlex.join(["robonet", "model", "ensemble", *args.ckpts, "--out", args.out]),
            **({"cameras": list(cameras.pop())} if len(cameras) == 1 and () not in cameras else {})}
    write_pretrained(args.ckpts, out, info)
    print(f"wrote {out}: an ensemble of {len(models)} {info['kind']} models "
          f"(robonet bench push --learned-policies learned --ckpt {shlex.quote(args.out)})")
    return 0


def _hybrid(args: argparse.Namespace) -> int:
    from robonet.models.shipped import write_hybrid

    out = Path(args.out)
    if out.is_dir():
        raise ModelError(f"--out {out}: a folder; name the hybrid's file")
    command = shlex.join(["robonet", "model", "hybrid", "--video", args.video, "--objects", args.objects,
                          "--radius", str(args.radius), "--out", args.out])
    write_hybrid(args.video, args.objects, out, args.radius, {"name": out.stem, "command": command})
    print(f"wrote {out}: {args.video}'s frames with its objects moved by {args.objects} "
          f"(robonet bench push --learned-policies learned --ckpt {shlex.quote(args.out)})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    model = sub.add_parser("model", help="model configs (video predictors, inverse and object models)")
    model_sub = model.add_subparsers(dest="model_command", required=True, metavar="ACTION")
    p = model_sub.add_parser("info", help="print a config's parameters and MACs per frame")
    p.add_argument("config", help=f"config name ({', '.join(config_names())})")
    p.set_defaults(func=_info)
    p = model_sub.add_parser("list", help="print the registered config names")
    p.set_defaults(func=_list)
    p = model_sub.add_parser("ensemble", help="keep several trained models as one file, planned as their ensemble")
    p.add_argument("ckpts", nargs="+", metavar="CKPT", help="checkpoints of models of one kind (RUN/last.pt)")
    p.add_argument("--out", required=True, help="the ensemble's file (written atomically)")
    p.set_defaults(func=_ensemble)
    p = model_sub.add_parser("hybrid", help="a video model whose designated objects move as object models say, "
                             "through the same warps")
    p.add_argument("--video", required=True, metavar="CKPT", help="a video model's checkpoint")
    p.add_argument("--objects", required=True, metavar="CKPT", help="an object model's checkpoint or an ensemble's")
    p.add_argument("--radius", type=float, default=OBJECT_RADIUS,
                   help=f"pixels round each object's step that move with it (default {OBJECT_RADIUS:g})")
    p.add_argument("--out", required=True, help="the hybrid's file (written atomically)")
    p.set_defaults(func=_hybrid)
