"""Train the pushing video model with the recipe of ``robonet.train.recipes`` and score it.

Run: python benchmarks/bench_train.py [--minutes 60] [--per-robot 400] [--out DIR]
     python benchmarks/bench_train.py --robots sawyer,panda,widowx --per-robot 200 --cameras sim055 --model tiny
         (the one-camera experiment of docs/models.md)
     python benchmarks/bench_train.py ... --init-from CKPT --planner-data 30
         (a round of on-policy data: CKPT's planner's own episodes, then fine-tuning on them)
    python benchmarks/bench_train.py ... --init-from CKPT2 --planner-ckpt CKPT,CKPT2 --planner-data 30,15
         (the next round: each round's episodes kept, on tasks of their own)
    python benchmarks/bench_train.py ... --init-from CKPT --candidate-data 100 --candidate-keep 12
         (the planner's candidates: sequences its CEM samples, each run from the task's start)

1. Collects pushing-rich exploration in the pushing tasks' own scenes (six robots, the task
   cameras, data seeds never used by a benchmark task; ``robonet.control.push_data``).
2. Trains ``base`` (coarse-to-fine flow) with the recipe in ``PUSH_RECIPE`` for a wall-clock
   budget. The run resumes: stop it at any point and run the same command again.
3. Evaluates closed loop on the held-out test split (PSNR/SSIM per predicted step against
   copy-last-frame) and, with ``--mixed-lab N``, on N trajectories of the plain mixed lab
   (random exploration over the whole table, any named camera) as well.

Writes benchmarks/results/train.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import torch
from common import markdown_table, write_results

from robonet.catalog import Catalog
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import push_planner
from robonet.control.push_data import (
    DATA_VERSION,
    PLANNER_DATA_SEED,
    Exploring,
    PushExploration,
    candidate_planner,
    check_candidate_keep,
    collect_candidate_data,
    collect_planner_data,
    collect_push_data,
)
from robonet.data import FrameCache
from robonet.errors import ConfigError
from robonet.flags import comma_list
from robonet.models.loading import read_state
from robonet.models.shipped import weights_dir, write_pretrained
from robonet.sim import collect_dataset
from robonet.sim.names import ROBOT_NAMES, robot_list
from robonet.train import TrainConfig, train
from robonet.train.evaluate import evaluate
from robonet.train.recipes import PUSH_RECIPE


def link_together(folder: Path, sources: list[Path]) -> Path:
    """One collection of the trajectories of ``sources``, as hard links (no copies), each named
    after its source's place in the list: two rounds of planner episodes share file names."""
    folder.mkdir(parents=True, exist_ok=True)
    for k, source in enumerate(sources):
        for path in sorted(source.glob("*.hdf5")):
            link = folder / f"{k}-{path.name}"
            if not link.exists():
                os.link(path, link)
    return folder


def scores(result: dict) -> dict[str, float]:
    per = result["per_step"]
    return {"psnr_gain_step1_db": per["psnr"][0] - per["copy_last_psnr"][0],
            "psnr_gain_step10_db": per["psnr"][9] - per["copy_last_psnr"][9],
            "ssim_gain_step10": per["ssim"][9] - per["copy_last_ssim"][9]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--per-robot", type=int, default=400)
    parser.add_argument("--mixed-lab", type=int, default=0, help="also score on this many mixed-lab trajectories")
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "robonet-bench-train"))
    parser.add_argument("--eval-only", action="store_true", help="score the run's last checkpoint as it stands")
    parser.add_argument("--robots", type=robot_list, default="all", help="comma-separated simulated robots, or all")
    parser.add_argument("--cameras", type=comma_list, default="",
                        help="named cameras instead of the tasks' own (e.g. sim055)")
    parser.add_argument("--model", default=PUSH_RECIPE.model)
    parser.add_argument("--init-from", default=None, metavar="CKPT",
                        help="start from this checkpoint's weights (a second stage of training)")
    parser.add_argument("--lr", type=float, default=PUSH_RECIPE.lr, help="peak learning rate (annealed to 0)")
    parser.add_argument("--object-track-weight", type=float, default=PUSH_RECIPE.object_track_weight,
                        help="the objects' designated pixels against the tool's in the track loss")
    parser.add_argument("--push-p", type=float, default=PushExploration.push_p,
                        help="share of exploration segments that push the object")
    parser.add_argument("--leave-p", type=float, default=PushExploration.leave_p,
                        help="share that leave it (straight away to past it)")
    parser.add_argument("--graze-p", type=float, default=PushExploration.graze_p,
                        help="share that pass close beside it (grazing or just missing); the rest go a random way")
    parser.add_argument("--moved-track-weight", type=float, default=PUSH_RECIPE.moved_track_weight,
                        help="a further factor on an object's points in clips where it moved more than 1 px")
    parser.add_argument("--gate-weight", type=float, default=PUSH_RECIPE.gate_weight,
                        help="> 0 gives the maps a contact gate, trained at this weight on whether each tracked "
                             "point moved in each step")
    parser.add_argument("--gate-lr", type=float, default=None, help="the contact gate's peak learning rate "
                        "(default: --lr)")
    parser.add_argument("--planner-data", type=comma_list, default="", metavar="N[,N...]",
                        help="also record N episodes per robot of the learned planner (learned-tracked, the "
                             "benchmark's planner) and train on them and the exploration, balanced half and half; "
                             "one N per --planner-ckpt")
    parser.add_argument("--planner-open-loop", type=int, default=1, metavar="K",
                        help="the recorded planner plans every K steps and runs its plan's first K actions "
                             "unchanged (1: MPC, as the benchmark runs it)")
    parser.add_argument("--candidate-data", type=int, default=0, metavar="N",
                        help="also record, for N pushing starts per robot, --candidate-keep of the sequences the "
                             "oracle planner's CEM samples at the first decision (robonet.control.candidates), "
                             "and train on them and the exploration, balanced")
    parser.add_argument("--candidate-keep", type=int, default=12, metavar="K", help="candidates kept per start")
    parser.add_argument("--planner-ckpt", type=comma_list, default="", metavar="CKPT[,CKPT...]",
                        help="the video model that planner uses (default: --init-from); several: one per DAgger "
                             "round, each recording its own tasks")
    parser.add_argument("--ship", default=None, metavar="NAME",
                        help="also write the model into the package as robonet.models.pretrained(NAME)")
    parser.add_argument("--use-state", action="store_true",
                        help="condition on the robot's state too (a model from --init-from learns to read it)")
    parser.add_argument("--tool-points", action="store_true",
                        help="draw the commanded tool's footprint beside each frame (a model from --init-from "
                             "learns to read it)")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                        help="torch threads (1 leaves a core to other work: two OpenMP teams on shared cores "
                             "slowed each other down 5-10x here)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    try:
        Exploring(args.push_p, args.leave_p, args.graze_p)
    except ConfigError as e:
        raise SystemExit(f"--push-p/--leave-p/--graze-p: {e}") from None
    try:  # the recipe's weights checked before any data is collected
        recipe = dataclasses.replace(PUSH_RECIPE, object_track_weight=args.object_track_weight,
                                     moved_track_weight=args.moved_track_weight, gate_weight=args.gate_weight,
                                     gate_lr=args.gate_lr, lr=args.lr, use_state=args.use_state,
                                     tool_points=args.tool_points)
    except ConfigError as e:
        raise SystemExit(f"--object-track-weight/--moved-track-weight/--gate-weight/--gate-lr: {e}") from None
    out = Path(args.out)
    ckpts = args.planner_ckpt or ([args.init_from] if args.init_from and args.planner_data else [])
    if len(ckpts) != len(args.planner_data):
        raise SystemExit(f"--planner-data: {len(args.planner_data)} counts for {len(ckpts)} planner checkpoints "
                         "(--planner-ckpt, or --init-from for one)")
    for ckpt in ckpts:
        if not Path(ckpt).is_file():
            raise SystemExit(f"{ckpt}: no such checkpoint (--planner-ckpt)")
    if args.candidate_data < 0:
        raise SystemExit(f"--candidate-data: {args.candidate_data} starts; it must be >= 0")
    try:
        check_candidate_keep(args.candidate_keep, candidate_planner())
    except ConfigError as e:
        raise SystemExit(f"--candidate-keep: {e}") from None
    if not 1 <= args.planner_open_loop <= push_planner().horizon:
        raise SystemExit(f"--planner-open-loop: {args.planner_open_loop} is not in [1, the planner's horizon "
                         f"{push_planner().horizon}]")
    robots, cameras = args.robots, tuple(args.cameras)
    tag = f"{'-'.join(robots) if robots != ROBOT_NAMES else 'all'}{'-' + '-'.join(cameras) if cameras else ''}"
    # The exploration's shares name the folder when they are not the defaults (push-base's data).
    shares = (args.push_p, args.leave_p)
    mix = "" if shares == (PushExploration.push_p, PushExploration.leave_p) else "-push{:g}-leave{:g}".format(*shares)
    if args.graze_p != PushExploration.graze_p:
        mix += f"-graze{args.graze_p:g}"
    data = out / (f"push-data-v{DATA_VERSION}-{args.per_robot}" + ("" if tag == "all" else f"-{tag}") + mix)
    t0 = time.time()
    collect_push_data(data, robots, args.per_robot, progress=True, cameras=cameras, push_p=args.push_p,
                      leave_p=args.leave_p, graze_p=args.graze_p)
    collect_s = time.time() - t0
    balance = PUSH_RECIPE.balance_by
    extra = []  # other kinds of data, each balanced against the exploration
    if args.planner_data:
        for i, (ckpt, n) in enumerate(zip(ckpts, map(int, args.planner_data), strict=True)):
            name = Path(ckpt).stem if Path(ckpt).stem != "last" else Path(ckpt).resolve().parent.name
            loop = f"-open{args.planner_open_loop}" if args.planner_open_loop > 1 else ""
            own = out / f"planner-data-v{DATA_VERSION}-{n}-{tag}-{name}{loop}"
            spec = PushPolicySpec("learned-tracked", push_planner(), ckpt)
            collect_planner_data(own, robots, n, spec, seed=PLANNER_DATA_SEED + i,
                                 camera=cameras[0] if cameras else None, open_loop=args.planner_open_loop)
            extra.append(own)
        mix += "-dagger" + "+".join(args.planner_data) + loop
    if args.candidate_data:
        own = out / f"candidate-data-v{DATA_VERSION}-{args.candidate_data}x{args.candidate_keep}-{tag}"
        collect_candidate_data(own, robots, args.candidate_data, args.candidate_keep,
                               camera=cameras[0] if cameras else None)
        extra.append(own)
        mix += f"-cand{args.candidate_data}x{args.candidate_keep}"
    if extra:
        names = "+".join([data.name, *(r.name for r in extra)])  # too long for one file name
        data = link_together(out / f"mixed-{hashlib.sha256(names.encode()).hexdigest()[:12]}", [data, *extra])
        # An equal share of the clips from each kind: a few hundred episodes would be lost among
        # the exploration.
        balance = [*balance, "policy_desc"]
    cat = Catalog.build(data)
    FrameCache.build(cat, PUSH_RECIPE.img_size)
    run = f"push-{args.model}" + ("" if tag == "all" else f"-{tag}") + mix
    if args.object_track_weight != PUSH_RECIPE.object_track_weight:
        run += f"-obj{args.object_track_weight:g}"
    if args.moved_track_weight != PUSH_RECIPE.moved_track_weight:
        run += f"-moved{args.moved_track_weight:g}"
    if args.gate_weight != PUSH_RECIPE.gate_weight:
        run += f"-gate{args.gate_weight:g}" + ("" if args.gate_lr is None else f"-lr{args.gate_lr:g}")
    if args.use_state:
        run += "-state"
    if args.tool_points:
        run += "-tool"
    if args.init_from:
        run += "-from-" + Path(args.init_from).parent.name
    cfg = dataclasses.replace(recipe, data=str(data), out=str(out / run), model=args.model,
                              budget_minutes=args.minutes, balance_by=balance)
    t1 = time.time()
    if args.eval_only:
        ckpt = Path(cfg.out) / "last.pt"
        if not ckpt.exists():
            raise SystemExit(f"{ckpt}: no run to score")
        cfg = TrainConfig.from_dict(read_state(ckpt)["train_config"])
    else:
        ckpt = train(cfg, init_from=args.init_from)  # resumes from its last.pt when it is there
    session_s = time.time() - t1
    state = read_state(ckpt)
    done, spent = int(state["step"]), float(state["extra"].get("seconds", 0.0))
    result = evaluate(ckpt, split="test")
    per = result["per_step"]
    rows = [["push (held-out test)", t, per["psnr"][t - 1], per["copy_last_psnr"][t - 1], per["ssim"][t - 1],
             per["copy_last_ssim"][t - 1]] for t in (1, 5, 10)]
    summary = {**scores(result), "train_steps": done, "train_minutes": spent / 60, "trajectories": len(cat),
               "test_clips": result["clips"]}
    detail = {"model_config": state["model_config"],
              "collect_s": collect_s, "this_session_train_s": session_s, "train_config": cfg.to_dict(),
              "evaluation": result}
    if args.mixed_lab:
        mixed = out / f"mixed-lab-{args.mixed_lab}"
        collect_dataset(mixed, robots=ROBOT_NAMES, n_per_robot=-(-args.mixed_lab // len(ROBOT_NAMES)), seed=77,
                        workers=2, cams=1, image_size=(96, 128), steps=30, progress=True)
        mixed_result = evaluate(ckpt, data=str(mixed), split="train", out=mixed)  # unseen: all of it is held out
        m = mixed_result["per_step"]
        rows += [["mixed lab", t, m["psnr"][t - 1], m["copy_last_psnr"][t - 1], m["ssim"][t - 1],
                  m["copy_last_ssim"][t - 1]] for t in (1, 5, 10)]
        summary.update({f"mixed_lab_{k}": v for k, v in scores(mixed_result).items()})
        detail["mixed_lab_evaluation"] = mixed_result
    table = markdown_table(["data", "predicted step", "PSNR model", "PSNR copy-last", "SSIM model",
                            "SSIM copy-last"], rows)
    print(table)
    notes = (("Scored as the run stood (--eval-only). " if args.eval_only else "") +
             f"`{cfg.model}` (flow from 1/{max(state['model_config']['flow_scales'])} up, unwarped source "
             f"{'on' if state['model_config'].get('static_source') else 'off'}) trained for {spent / 60:.1f} "
             f"minutes ({done} steps of batch "
             f"{cfg.batch_size}, {cfg.loss}, precision {cfg.precision}) on {len(cat)} pushing trajectories "
             f"({', '.join(robots)}; {'cameras ' + ', '.join(cameras) if cameras else 'the tasks cameras'}; "
             f"96x128 cached at 48x64); evaluated closed loop on the {result['clips']} clips "
             "of the held-out test split" + (f" and on {args.mixed_lab} mixed-lab trajectories" if args.mixed_lab
                                             else "") + ".")
    # The run's own command: scoring (--eval-only) and shipping do not change what was trained.
    argv, kept = iter(sys.argv[1:]), []
    for arg in argv:
        if arg == "--ship":
            next(argv, None)  # and its NAME
        elif arg != "--eval-only" and not arg.startswith("--ship="):
            kept.append(arg)
    detail["command"] = "python " + " ".join(["benchmarks/bench_train.py", *kept])
    detail["scored_by"] = "python " + " ".join(["benchmarks/bench_train.py", *sys.argv[1:]])
    write_results("train", summary, detail, table, notes)
    print(json.dumps(summary, indent=2))
    if args.ship:
        dest = write_pretrained(ckpt, weights_dir() / f"{args.ship}.pt", {
            "name": args.ship, "robots": list(robots), "cameras": list(cameras), "trajectories": len(cat),
            "command": detail["command"], "scores": summary})
        print(f"wrote {dest} ({dest.stat().st_size / 1e6:.1f} MB): robonet.models.pretrained({args.ship!r})")


if __name__ == "__main__":
    main()
