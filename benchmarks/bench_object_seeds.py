"""The object model's pushing row in one command: collect, train several seeds, plan with each.

Run: python benchmarks/bench_object_seeds.py --work DIR [--seeds 10] [--first-seed 0] [--collections 1]
     [--tasks 50] [--push-weight 1] [--push-path-weight 3] [--reuse-baselines RESULTS]
     [--rows each,ensemble] [--ship NAME]

Runs the recipe of docs/models.md (rounds 22-25) as the project's own commands, each of which
resumes, so a stopped run continues where it was and a finished step costs nothing:
1. ``robonet object collect`` twice into DIR/motion (240 starts per robot, the planner's 6 cm
   steps) and DIR/motion15 (120 per robot at 1.5 cm), camera ``workspace-top``: about 24-40
   minutes on 2 cores; with ``--collections N`` N such pairs of other starts (DIR/motion-k and
   DIR/motion15-k, task seed 4000 + 1000 (k - 1)), as many times the data;
2. ``robonet object train`` on all of them, once per seed, into DIR/seed-S: 1.6-2.5 minutes each;
3. ``benchmarks/bench_planning.py`` on 150 tasks (with the default ``--tasks 50``): row
   ``each`` plans with every seed's model alone (``--each``, about 1.7 minutes a model); row
   ``ensemble`` with all of them as one ensemble (a plan costs the models' mean; docs/models.md,
   round 30), whose results take the suffix ``ensemble`` (after ``ROBONET_RESULTS_SUFFIX``'s).
   Seeds are a row's unit: between models trained alike success spreads by 3-5 points, more
   than most differences between recipes (round 24).
The results are bench_planning.py's (``ROBONET_RESULTS_SUFFIX`` names them as there).
``--ship NAME`` then writes the models into the package, loadable by name, with a card holding
these commands, the planner's cost weights and the rows' figures: with the ``ensemble`` row,
all seeds' models as one ensemble's file; else the first seed's model.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

from common import RESULTS, ROOT, recorded_command

from robonet.flags import known_names

CAMERA = "workspace-top"


ROWS = ("each", "ensemble")
# robonet object collect's default task seed of the starts
COLLECT_SEED = 4000


def tag(k: int) -> str:
    """The folder names' suffix of the k-th collection (from 1)."""
    return "" if k == 1 else f"-{k}"


def sample_folders(args: argparse.Namespace) -> list[str]:
    return [str(Path(args.work) / f"{name}{tag(k)}") for k in range(1, args.collections + 1)
            for name in ("motion", "motion15")]


def seeds(args: argparse.Namespace) -> range:
    return range(args.first_seed, args.first_seed + args.seeds)


def model_path(args: argparse.Namespace, seed: int) -> Path:
    return Path(args.work) / f"seed-{seed}" / "last.pt"


def row_suffix(row: str) -> str:
    """The results suffix of a row: the ensemble's is set apart from the members' row."""
    suffix = os.environ.get("ROBONET_RESULTS_SUFFIX", "").strip()
    return "_".join(filter(None, [suffix, "ensemble" if row == "ensemble" else ""]))


def commands(args: argparse.Namespace) -> tuple[list[list[str]], list[list[str]], dict[str, list[str]]]:
    """The data commands, the training commands (one per seed) and each row's planning one."""
    work = Path(args.work)
    robonet = [str(Path(sys.executable).with_name("robonet"))]
    data = []
    folders = sample_folders(args)
    for k, (motion, motion15) in enumerate(zip(folders[::2], folders[1::2], strict=True), start=1):
        # the first collection is the starts' default seed, as earlier rounds collected it
        seed = [] if k == 1 else ["--seed", str(COLLECT_SEED + 1000 * (k - 1))]
        data += [robonet + ["object", "collect", "--out", motion, "--per-robot", "240", "--camera", CAMERA, *seed],
                 robonet + ["object", "collect", "--out", motion15, "--per-robot", "120", "--camera", CAMERA,
                            "--planner-step", "0.015", *seed]]
    train = [robonet + ["object", "train", "--samples", *folders, "--out", str(work / f"seed-{s}"),
                        "--seed", str(s)] for s in seeds(args)]
    ckpts = ",".join(str(model_path(args, s)) for s in seeds(args))
    plan = [sys.executable, str(ROOT / "benchmarks" / "bench_planning.py"), "--skip-timing", "--camera", CAMERA,
            "--learned-policies", "learned", "--tasks", str(args.tasks), "--push-weight", f"{args.push_weight:g}",
            "--push-path-weight", f"{args.push_path_weight:g}", "--ckpt", ckpts]
    plan += ["--reuse-baselines", args.reuse_baselines] if args.reuse_baselines else []
    rows = {"each": plan + ["--each"], "ensemble": plan}
    return data, train, {row: rows[row] for row in args.rows}


def shown(command: list[str], work: str) -> str:
    """A command as a user would type it: the console script and the script by their names, the
    work folder as WORK."""
    words = ["robonet" if w.endswith("/robonet") else "python" if w == sys.executable else w for w in command]
    return shlex.join(w.replace(str(ROOT) + "/", "").replace(work, "WORK") for w in words)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--work", required=True, help="folder for the samples and the models (resumes)")
    parser.add_argument("--seeds", type=int, default=10, help="models trained alike, seeds F..F+N-1")
    parser.add_argument("--first-seed", type=int, default=0, metavar="F", help="the first of the seeds")
    parser.add_argument("--collections", type=int, default=1, metavar="N",
                        help="pairs of collections the models train on, the k-th of task seed 4000 + 1000 (k - 1)")
    parser.add_argument("--tasks", type=int, default=50, help="pushing tasks per robot for each model")
    parser.add_argument("--push-weight", type=float, default=1.0)
    parser.add_argument("--push-path-weight", type=float, default=3.0)
    parser.add_argument("--reuse-baselines", default=None, metavar="RESULTS",
                        help="take random and oracle from benchmarks/results/RESULTS (bench_planning.py's option)")
    parser.add_argument("--rows", type=lambda t: known_names(t, ROWS, "row", f"known: {', '.join(ROWS)}"),
                        default=("each",), help=f"comma-separated planning rows, of {', '.join(ROWS)} (default each)")
    parser.add_argument("--ship", default=None, metavar="NAME",
                        help="ship the models as NAME: their ensemble with the ensemble row, else the first seed's")
    args = parser.parse_args()
    if args.seeds < 1 or args.tasks < 1 or args.collections < 1 or args.first_seed < 0:
        raise SystemExit(f"--seeds, --tasks and --collections must be at least 1 and --first-seed at least 0, got "
                         f"{args.seeds}, {args.tasks}, {args.collections} and {args.first_seed}")
    if args.seeds < 2 and "each" in args.rows:
        raise SystemExit("--rows each: needs at least 2 --seeds (with one, plan the ensemble row)")
    data, train, rows = commands(args)
    for command in [*data, *train]:
        run(command)
    for row, command in rows.items():
        if row_done(args, row, command):
            print(f"row {row}: done ({row_file(row).relative_to(ROOT)} holds it, written after its models)")
        else:
            run(command, row_suffix(row))
    if args.ship:
        ship(args, data, train, rows)


def run(command: list[str], suffix: str | None = None) -> None:
    print(f"$ {shlex.join(command)}", flush=True)
    env = None if suffix is None else {**os.environ, "ROBONET_RESULTS_SUFFIX": suffix}
    if subprocess.run(command, env=env).returncode:
        raise SystemExit(f"failed: {shlex.join(command)}")


def row_file(row: str) -> Path:
    return RESULTS / f"{'_'.join(filter(None, ['planning', row_suffix(row)]))}.json"


def row_results(row: str) -> dict:
    return json.loads(row_file(row).read_text())


def row_done(args: argparse.Namespace, row: str, command: list[str]) -> bool:
    """Whether the row's results are there from this very command, written after every model
    it plans with: a row resumes like the other steps (the planning is the longest)."""
    path = row_file(row)
    if not path.is_file():
        return False
    made = recorded_command(command[1:])
    newest = max(model_path(args, s).stat().st_mtime for s in seeds(args))
    return row_results(row).get("command") == made and path.stat().st_mtime > newest


# The summary's timing is the video model's: left out of a card.
ROW_FIGURES = ("learned_success", "learned_over_oracle", "learned_success_sd", "learned_models", "learned_tasks",
               "learned_replan_seconds", "oracle_success", "oracle_tasks")


def ship(args: argparse.Namespace, data: list[list[str]], train: list[list[str]], rows: dict[str, list[str]]) -> None:
    """The models into the package: all seeds' as one ensemble with the ensemble row, else the
    first seed's; the card holds the commands that made them, the planner's weights and the rows'
    figures."""
    from robonet.data.object_samples import load_folders
    from robonet.models.shipped import weights_dir, write_pretrained

    ensemble = "ensemble" in rows
    scores: dict = {}
    for row in rows:
        summary = row_results(row)["summary"]
        figures = {k: summary[k] for k in ROW_FIGURES if k in summary}
        scores.update(figures if row == ("ensemble" if ensemble else "each") else
                      {f"alone_{k}": v for k, v in figures.items() if k.startswith("learned_")})
    if not ensemble:
        own = row_results("each")["detail"]["control"].get("per_model", {}).get(str(model_path(args, args.first_seed)))
        scores.update({f"this_model_{k}": v for k, v in (own or {}).get("learned", {}).items()
                       if k in ("success", "final_distance_cm", "replan_seconds")})
    shipped = [model_path(args, s) for s in (seeds(args) if ensemble else [args.first_seed])]
    this = shown([sys.executable, str(Path(__file__).resolve()), *sys.argv[1:]], args.work)
    suffix = os.environ.get("ROBONET_RESULTS_SUFFIX", "").strip()
    info = {"name": args.ship, "kind": "object", "models": len(shipped),
            # to tell whether a collection made alike elsewhere is the same samples
            "samples_digest": {Path(f).name: load_folders([f]).digest() for f in sample_folders(args)},
            "command": (f"ROBONET_RESULTS_SUFFIX={suffix} " if suffix else "") + this,
            "robots": ["sawyer", "panda", "widowx"], "cameras": [CAMERA],
            "commands": [shown(c, args.work) for c in [*data, *(train if ensemble else train[:1]), *rows.values()]],
            "planner": {"push_weight": args.push_weight, "push_path_weight": args.push_path_weight},
            "scores": scores}
    dest = write_pretrained(shipped, weights_dir() / f"{args.ship}.pt", info)
    print(f"wrote {dest} ({dest.stat().st_size / 1e6:.1f} MB): robonet.models.pretrained({args.ship!r})")


if __name__ == "__main__":
    main()
