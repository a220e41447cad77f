"""The object model's pushing row in one command: collect, train several seeds, plan with each.

Run: python benchmarks/bench_object_seeds.py --work DIR [--seeds 10] [--tasks 50] [--push-weight 1]
     [--push-path-weight 3] [--reuse-baselines RESULTS] [--ship NAME]

Runs the recipe of docs/models.md (rounds 22-25) as the project's own commands, each of which
resumes, so a stopped run continues where it was and a finished step costs nothing:
1. ``robonet object collect`` twice into DIR/motion (240 starts per robot, the planner's 6 cm
   steps) and DIR/motion15 (120 per robot at 1.5 cm), camera ``workspace-top``: about 40
   minutes on 2 cores;
2. ``robonet object train`` on both, once per seed, into DIR/seed-S: about 2.5 minutes each;
3. ``benchmarks/bench_planning.py --each`` with every seed's model: 150 tasks per model (with
   the default ``--tasks 50``), about 1.7 minutes a model. Seeds are the row's unit: between
   models trained alike success spreads by 3-5 points, more than most differences between
   recipes (round 24).
The results are bench_planning.py's (``ROBONET_RESULTS_SUFFIX`` names them as there).
``--ship NAME`` then writes seed 0's model into the package, loadable by name, with a card
holding these commands, the planner's cost weights and the row's figures.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

from common import RESULTS, ROOT, suffixed

CAMERA = "workspace-top"


def commands(args: argparse.Namespace) -> tuple[list[list[str]], list[list[str]], list[str]]:
    """The data commands, the training commands (one per seed) and the planning one."""
    work = Path(args.work)
    robonet = [str(Path(sys.executable).with_name("robonet"))]
    data = [robonet + ["object", "collect", "--out", str(work / "motion"), "--per-robot", "240", "--camera", CAMERA],
            robonet + ["object", "collect", "--out", str(work / "motion15"), "--per-robot", "120", "--camera", CAMERA,
                       "--planner-step", "0.015"]]
    train = [robonet + ["object", "train", "--samples", str(work / "motion"), str(work / "motion15"),
                        "--out", str(work / f"seed-{s}"), "--seed", str(s)] for s in range(args.seeds)]
    ckpts = ",".join(str(work / f"seed-{s}" / "last.pt") for s in range(args.seeds))
    plan = [sys.executable, str(ROOT / "benchmarks" / "bench_planning.py"), "--skip-timing", "--camera", CAMERA,
            "--learned-policies", "learned", "--tasks", str(args.tasks), "--push-weight", f"{args.push_weight:g}",
            "--push-path-weight", f"{args.push_path_weight:g}", "--ckpt", ckpts]
    plan += ["--each"] if args.seeds > 1 else []
    plan += ["--reuse-baselines", args.reuse_baselines] if args.reuse_baselines else []
    return data, train, plan


def shown(command: list[str], work: str) -> str:
    """A command as a user would type it: the console script and the script by their names, the
    work folder as WORK."""
    words = ["robonet" if w.endswith("/robonet") else "python" if w == sys.executable else w for w in command]
    return shlex.join(w.replace(str(ROOT) + "/", "").replace(work, "WORK") for w in words)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--work", required=True, help="folder for the samples and the models (resumes)")
    parser.add_argument("--seeds", type=int, default=10, help="models trained alike, seeds 0..N-1")
    parser.add_argument("--tasks", type=int, default=50, help="pushing tasks per robot for each model")
    parser.add_argument("--push-weight", type=float, default=1.0)
    parser.add_argument("--push-path-weight", type=float, default=3.0)
    parser.add_argument("--reuse-baselines", default=None, metavar="RESULTS",
                        help="take random and oracle from benchmarks/results/RESULTS (bench_planning.py's option)")
    parser.add_argument("--ship", default=None, metavar="NAME", help="ship seed 0's model as NAME")
    args = parser.parse_args()
    if args.seeds < 1 or args.tasks < 1:
        raise SystemExit(f"--seeds and --tasks must be at least 1, got {args.seeds} and {args.tasks}")
    data, train, plan = commands(args)
    for command in [*data, *train, plan]:
        print(f"$ {shlex.join(command)}", flush=True)
        if subprocess.run(command).returncode:
            raise SystemExit(f"failed: {shlex.join(command)}")
    if args.ship:
        ship(args, [*data, train[0], plan])


def ship(args: argparse.Namespace, made: list[list[str]]) -> None:
    """Seed 0's model into the package; ``made``: the commands that made it and its row."""
    from robonet.models.shipped import weights_dir, write_pretrained

    results = json.loads((RESULTS / f"{suffixed('planning')}.json").read_text())
    ckpt = Path(args.work) / "seed-0" / "last.pt"
    own = results["detail"]["control"].get("per_model", {}).get(str(ckpt), {}).get("learned", {})
    row = ("learned_success", "learned_over_oracle", "learned_success_sd", "learned_models", "learned_tasks",
           "oracle_success", "oracle_tasks")  # the summary's timing is the video model's: left out
    suffix = os.environ.get("ROBONET_RESULTS_SUFFIX", "").strip()
    this = shown([sys.executable, str(Path(__file__).resolve()), *sys.argv[1:]], args.work)
    info = {"name": args.ship, "kind": "object",
            "command": (f"ROBONET_RESULTS_SUFFIX={suffix} " if suffix else "") + this,
            "robots": ["sawyer", "panda", "widowx"], "cameras": [CAMERA],
            "commands": [shown(c, args.work) for c in made],
            "planner": {"push_weight": args.push_weight, "push_path_weight": args.push_path_weight},
            "scores": {**{k: results["summary"][k] for k in row if k in results["summary"]},
                       **{f"this_model_{k}": own[k] for k in ("success", "final_distance_cm", "replan_seconds")
                          if k in own}}}
    dest = write_pretrained(ckpt, weights_dir() / f"{args.ship}.pt", info)
    print(f"wrote {dest} ({dest.stat().st_size / 1e6:.1f} MB): robonet.models.pretrained({args.ship!r})")


if __name__ == "__main__":
    main()
