"""Visual-foresight planning: replanning cost against pure model time, and the control table.

Run: python benchmarks/bench_planning.py [--ckpt CKPT] [--repeat 3] [--tasks 10]

Part 1 times one replanning step of designated-pixel MPC (600 samples x 15 steps x 3 CEM
iterations, the original budget) for each model config in bf16 and fp32, interleaved with
the model's batched inference alone for the same predicted frames (3 x 600 x 15); the
planner's overhead is the ratio minus one. Weights do not change the compute, so these
models are freshly initialised.

Part 2 is ``robonet bench push``: pushing on seeded tasks (3 robots x 10 by default)
with random actions, the simulator-oracle planner and the learned planner. The learned
model is by default the one that ships, ``robonet.models.pretrained("push-base")`` (made by
``benchmarks/bench_train.py --ship``), on the camera its card names.

Writes benchmarks/results/planning.json, docs/benchmarks/planning.md (+ .png) and a GIF per
robot and policy into docs/benchmarks/control/.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from common import DOCS, RESULTS, bar_chart, interleaved_medians, markdown_table, suffixed, write_results

from robonet.control.learned import LearnedPredictor, checkpoint_list, planner_step
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_benchmark import build_report, episodes_of, format_report, run_control_benchmark
from robonet.control.push_config import LEARNED, PUSH_STEP, ControlBenchConfig, push_planner
from robonet.errors import ConfigError, RoboNetError
from robonet.flags import comma_list
from robonet.models import build
from robonet.models.precision import autocast, to_channels_last
from robonet.models.shipped import card_camera, checkpoint_card, pretrained_path
from robonet.planning import PixelMPC, PlannerConfig, point_maps
from robonet.planning.optimizer import LAST_WEIGHT
from robonet.sim.names import robot_list

DEFAULT_CKPT = pretrained_path("push-base")  # shipped; benchmarks/bench_train.py --ship push-base made it


def camera_of(ckpt: str | Path, camera: str | None) -> str | None:
    """``camera``, else the first camera on the model's card (what a shipped model was trained
    with), else None (each task its own)."""
    return camera or card_camera(checkpoint_card(checkpoint_list(ckpt)[0]))


def replan_timing(config: str, precision: str, repeat: int, planner: PlannerConfig) -> dict[str, float]:
    torch.manual_seed(0)
    model = build(config).eval()
    to_channels_last(model)
    h, w = model.config.image_size
    frames = torch.rand(2, 3, h, w)
    actions = torch.zeros(1, 4)
    maps = point_maps(torch.tensor([[h / 2, w / 3]]), (h, w))
    mpc = PixelMPC(LearnedPredictor(model, precision), torch.tensor([[h / 3, w / 2]]), planner)
    future = torch.randn(planner.samples, planner.horizon, 4) * 0.03

    def pure() -> None:
        with autocast(precision):
            for _ in range(planner.iterations):
                model.predict(frames[None], actions[None], future, pixel_maps=maps[None])

    def replan() -> None:
        mpc.reset()
        mpc.act(frames, actions, maps)

    with autocast(precision):  # warm-up at a fraction of the cost of a full round
        model.predict(frames[None], actions[None], future[:32], pixel_maps=maps[None])
    medians = interleaved_medians({"pure": pure, "replan": replan}, repeat=repeat, warmup=0)
    return {"replan_seconds": medians["replan"], "pure_model_seconds": medians["pure"],
            "planner_overhead": medians["replan"] / medians["pure"] - 1,
            "frames_per_s": planner.iterations * planner.samples * planner.horizon / medians["pure"]}


def outcomes(report: dict, policy: str) -> dict[str, int]:
    """How a policy's episodes ended beside where they started: closer to the goal by more than
    1 cm, with the object left within 1 cm of its start distance, or knocked beyond 25 cm."""
    episodes = report["episodes"][policy]
    start = np.array([e["initial_distance"] for e in episodes]) * 100
    final = np.array([e["final_distance"] for e in episodes]) * 100
    return {"closer_by_1cm": int((final < start - 1).sum()), "unmoved_within_1cm": int((abs(final - start) <= 1).sum()),
            "beyond_25cm": int((final > 25).sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default=str(DEFAULT_CKPT),
                        help="video model for the learned planner; several, comma-separated, plan as an ensemble")
    parser.add_argument("--each", action="store_true",
                        help="with several comma-separated --ckpt (models trained alike but for the seed), run the "
                             "learned planner once with each instead of as their ensemble: the success is their "
                             "mean, beside its spread between the models (learned_success_sd)")
    parser.add_argument("--gate-sharpness", type=float, default=1.0,
                        help="a factor on the models' contact-gate logits (above 1: each gate nearer 0 or 1)")
    parser.add_argument("--disagreement", type=float, default=0.0,
                        help="with an ensemble --ckpt, a plan costs the models' mean plus this many standard "
                             "deviations of their costs")
    parser.add_argument("--last-weight", type=float, default=LAST_WEIGHT,
                        help="the learned planner's cost: the weight of a plan's last step (each earlier one weighs 1)")
    parser.add_argument("--push-weight", type=float, default=0.0,
                        help="both planners' cost (oracle and learned): this many times how far, in pixels, a plan "
                             "leaves the tool from the point behind the object away from its goal")
    parser.add_argument("--push-path-weight", type=float, default=0.0,
                        help="both planners' cost: this many times the same distance's mean over the plan's steps")
    parser.add_argument("--learned-policies", type=comma_list, default=",".join(LEARNED),
                        help=f"which learned planners to run, of {', '.join(LEARNED)}")
    parser.add_argument("--configs", default="tiny,base,large")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--samples", default="large=60",
                        help="CONFIG=N,...: fewer than 600 samples for configs too slow to time at full size")
    parser.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx")
    parser.add_argument("--tasks", type=int, default=10, help="per robot")
    parser.add_argument("--steps", type=int, default=15)
    parser.add_argument("--oracle-samples", type=int, default=60)
    parser.add_argument("--learned-samples", type=int, default=60)
    parser.add_argument("--learned-step", type=float, default=None,
                        help="the learned planner's largest step in x and y, metres (default: the one an object "
                             f"model records, else {PUSH_STEP})")
    parser.add_argument("--oracle-step", type=float, default=PUSH_STEP,
                        help="the oracle planner's largest step in x and y, metres")
    parser.add_argument("--horizon", type=int, default=8)
    parser.add_argument("--camera", default=None, help="one named camera for every task (e.g. sim055); default: "
                        "the camera on the model's card (a shipped model's), else each task's own")
    parser.add_argument("--skip-timing", action="store_true")
    parser.add_argument("--reuse-baselines", nargs="?", const="planning.json", default=None, metavar="RESULTS",
                        help="run the learned planner only; take random and oracle (and with --skip-timing, the "
                             "timing) from benchmarks/results/RESULTS (default planning.json), whose tasks and "
                             "planners must be the same")
    parser.add_argument("--timing-only", action="store_true", help="print the timing table and stop")
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    baselines = None if args.reuse_baselines is None else RESULTS / Path(args.reuse_baselines).name
    if baselines is not None and not baselines.is_file():
        raise SystemExit(f"--reuse-baselines: no {baselines}")
    for ckpt in checkpoint_list(args.ckpt):
        if not Path(ckpt).exists():
            raise SystemExit(f"{ckpt}: no video model; run benchmarks/bench_train.py first or pass --ckpt")
    try:  # the learned planner's own checks, before any episode runs
        PushPolicySpec("learned", ckpt=args.ckpt, disagreement=args.disagreement, gate_sharpness=args.gate_sharpness,
                       last_weight=args.last_weight, push_weight=args.push_weight,
                       push_path_weight=args.push_path_weight)
    except ConfigError as e:
        raise SystemExit(f"--disagreement/--gate-sharpness/--last-weight/--push-weight/--push-path-weight: {e}") \
            from None
    models = checkpoint_list(args.ckpt) if args.each else [args.ckpt]
    if args.each and (len(models) < 2 or args.disagreement):
        raise SystemExit("--each: needs several comma-separated --ckpt, and plans with each alone (no --disagreement)")
    try:
        args.learned_step = planner_step(args.ckpt, args.learned_step)
    except RoboNetError as e:
        raise SystemExit(f"--ckpt: {e}") from None
    try:
        oracle_planner = push_planner(args.oracle_samples, args.horizon, step=args.oracle_step)
        learned_planner = push_planner(args.learned_samples, args.horizon, step=args.learned_step)
    except ConfigError as e:
        raise SystemExit(f"--oracle-step/--learned-step: {e}") from None
    unknown = [p for p in args.learned_policies if p not in LEARNED]
    if unknown:
        raise SystemExit(f"--learned-policies: unknown {', '.join(unknown)}; known: {', '.join(LEARNED)}")
    learned = tuple(args.learned_policies)
    policies_run = ("random", "oracle", *learned)

    samples = {name: int(n) for name, n in (item.split("=") for item in args.samples.split(",") if item)}
    timing: dict[str, dict[str, float]] = {}
    for config in [] if args.skip_timing else args.configs.split(","):
        planner = PlannerConfig(samples=samples.get(config, 600), horizon=15, iterations=3)
        for precision in ("bf16", "fp32"):
            began = time.time()
            key = f"{config}/{precision}" + ("" if planner.samples == 600 else f" ({planner.samples} samples)")
            timing[key] = replan_timing(config, precision, args.repeat, planner)
            print(f"{key}: {timing[key]} ({time.time() - began:.0f} s)", flush=True)
    if args.skip_timing:  # the timing of an earlier --timing-only run, measured on a quieter machine
        previous = json.loads((baselines or RESULTS / "planning.json").read_text())
        timing, timing_command = previous["detail"]["timing"], previous["detail"]["timing_command"]
    else:
        timing_command = "python " + " ".join(["benchmarks/bench_planning.py", *sys.argv[1:]])
    timing_table = markdown_table(
        ["model/precision", "replan s (Nx15x3)", "pure model s", "planner overhead", "frames/s"],
        [[k, v["replan_seconds"], v["pure_model_seconds"], f"{v['planner_overhead']:+.1%}", v["frames_per_s"]]
         for k, v in timing.items()])
    timing_summary = {"replan_seconds": timing["base/bf16"]["replan_seconds"],
                      "planner_overhead": timing["base/bf16"]["planner_overhead"]}
    if args.timing_only:
        print(timing_table)
        write_results("planning", timing_summary, {"timing": timing, "timing_command": timing_command},
                      "## Replanning time\n\n" + timing_table)
        return
    cfg = ControlBenchConfig(robots=args.robots, per_robot=args.tasks, steps=args.steps,
                             ckpt=args.ckpt, disagreement=args.disagreement, gate_sharpness=args.gate_sharpness,
                             last_weight=args.last_weight, push_weight=args.push_weight,
                             push_path_weight=args.push_path_weight, oracle=oracle_planner, learned=learned_planner,
                             camera=camera_of(args.ckpt, args.camera), policies=policies_run)
    previous = json.loads(baselines.read_text())["detail"]["control"] if baselines else None
    if previous is not None:
        # More tasks than the baselines ran is allowed: the seeded tasks' first ones are theirs.
        same = ("robots", "seed", "steps", "oracle", "goal_distance", "radius", "camera",
                *(name for name, _, _, read_by in cfg.cost_options() if "oracle" in read_by))
        defaults = dataclasses.asdict(ControlBenchConfig())  # what a baseline run before a field existed had
        mismatch = [k for k in same if json.loads(json.dumps(dataclasses.asdict(cfg)[k]))
                    != previous["config"].get(k, defaults[k])]
        mismatch += ["per_robot (fewer)"] if cfg.per_robot < previous["config"]["per_robot"] else []
        if mismatch:
            raise SystemExit(f"--reuse-baselines: {baselines.name} differs in {', '.join(mismatch)}; run them all")
        cfg = dataclasses.replace(cfg, policies=learned)
    # A fresh folder: one shared across runs handed the last run's baseline GIFs to a run that reuses baselines.
    out = Path(tempfile.mkdtemp(prefix="robonet-bench-control-"))
    began = time.time()
    # With --each, the baselines run with the first model only: they do not depend on it.
    runs = [run_control_benchmark(dataclasses.replace(cfg, ckpt=ckpt, out=str(out / str(k)),
                                                      policies=cfg.policies if k == 0 else learned))
            for k, ckpt in enumerate(models)]
    control_minutes = (time.time() - began) / 60
    report = runs[0]
    if previous is not None or len(runs) > 1:
        results = {p: episodes_of(previous or runs[0], p) for p in ("random", "oracle")}
        results.update({p: [e for run in runs for e in episodes_of(run, p)] for p in learned})
        cfg = dataclasses.replace(cfg, policies=policies_run)
        report = build_report(cfg, results)
    if len(runs) > 1:
        report["per_model"] = {ckpt: {p: run["policies"][p] for p in learned} for ckpt, run in zip(models, runs,
                                                                                                   strict=True)}
    print(format_report(report))

    gifs = DOCS / suffixed("control")
    gifs.mkdir(parents=True, exist_ok=True)
    for robot in cfg.robots:
        for policy in cfg.policies:
            gif = out / "0" / "gifs" / f"{policy}_{robot}-00.gif"
            if gif.exists():  # a reused baseline keeps the GIF of the run it came from
                shutil.copyfile(gif, gifs / gif.name)
    shutil.rmtree(out, ignore_errors=True)

    policies = report["policies"]
    key = lambda policy: policy.replace("-", "_")  # noqa: E731
    oracle = max(policies["oracle"]["success"], 1e-9)
    summary = {**timing_summary, **{f"{key(p)}_success": policies[p]["success"] for p in policies},
               **{f"{key(p)}_over_oracle": policies[p]["success"] / oracle for p in learned},
               **{f"{key(p)}_{name}": count for p in learned for name, count in outcomes(report, p).items()},
               **{f"{key(p)}_tasks": policies[p]["tasks"] for p in learned},
               # replan_seconds is the timing table's (a video model at the original budget, maybe reused):
               # this row's own planner, median over its episodes, is beside it.
               **{f"{key(p)}_replan_seconds": policies[p]["replan_seconds"] for p in learned},
               "oracle_tasks": policies["oracle"]["tasks"], "control_minutes": control_minutes}
    if len(runs) > 1:
        for p in learned:
            each = [run["policies"][p]["success"] for run in runs]
            summary[f"{key(p)}_success_sd"] = float(np.std(each, ddof=1))
            summary[f"{key(p)}_models"] = len(each)
    def row(policy: str, robot: str, s: dict) -> list:
        distance = f"{s['final_distance_cm']:.1f} ± {s['final_distance_se_cm']:.1f}"
        return [policy, robot, s["tasks"], f"{s['success']:.0%}", distance, s["replan_seconds"]]

    rows = [row(p, "all", s) for p, s in policies.items()]
    rows += [row(p, robot, s) for p, robots in report["per_robot"].items() for robot, s in robots.items()]
    control_table = markdown_table(["policy", "robot", "tasks", "success", "final distance cm (± s.e.)",
                                    "median replan s"], rows)
    table = "## Replanning time\n\n" + timing_table + "\n\n## Control\n\n" + control_table
    print(table)
    bar_chart("planning", list(cfg.robots) + ["all"],
              {p: [report["per_robot"][p][r]["success"] for r in cfg.robots] + [policies[p]["success"]]
               for p in cfg.policies}, "success rate")
    def gif_link(policy: str, robot: str) -> str:  # a reused baseline's GIF stays where its run put it
        name = f"{policy}_{robot}-00.gif"
        folder = gifs if (gifs / name).exists() or previous is None else DOCS / baselines.stem.replace("planning",
                                                                                                     "control", 1)
        return f"[{policy} {robot}]({folder.name}/{name})"

    gif_list = " ".join(gif_link(p, r) for r in cfg.robots for p in cfg.policies)
    filmed = f"camera {cfg.camera} for every task" if cfg.camera else "each task's own camera"
    notes = (f"Tasks ({filmed}): one object per scene, a goal {cfg.goal_distance * 100:.0f} cm away, success within "
             f"{cfg.radius * 100:.0f} cm after {cfg.steps} actions; the tool starts 8 cm beside the object, low "
             f"over the table. Planners: CEM over (dx, dy, dz), horizon {args.horizon}, 3 iterations, "
             f"{args.oracle_samples} samples for the oracle (physics rollouts, nothing rendered) and "
             f"{args.learned_samples} for the learned model ("
             + (f"each of {len(models)} alone, their episodes pooled: {args.ckpt}" if len(models) > 1 else args.ckpt)
             + (f"; steps of at most {args.learned_step * 100:g} cm in x and y, against the oracle's "
                f"{args.oracle_step * 100:g}" if args.learned_step != args.oracle_step else
                f"; both with steps of at most {args.learned_step * 100:g} cm in x and y"
                if args.learned_step != PUSH_STEP else "")
             + (f"; a plan costs the models' mean plus {args.disagreement:g} standard deviations"
                if args.disagreement else "")
             + (f"; contact-gate logits times {args.gate_sharpness:g}" if args.gate_sharpness != 1 else "")
             + (f"; both planners' cost adds {args.push_weight:g} times the tool's distance from the push point"
                if args.push_weight else "")
             + (f"; both planners' cost adds {args.push_path_weight:g} times that distance's mean over the plan's steps"
                if args.push_path_weight else "")
             + "), replanning every step, the designated "
             "pixel carried by predictor propagation (learned) or re-read each step where the simulator puts the "
             f"object, as a perfect point tracker would (learned-tracked). The control part took "
             f"{control_minutes:.1f} minutes on "
             f"{cfg.workers} workers" + (" for the learned planner alone: random and oracle episodes are those of "
                                        f"the run of {baselines.name} on the same seeded tasks and planner "
                                        "(--reuse-baselines)" if previous is not None else "")
             + (f"; the learned planner ran {cfg.per_robot} tasks per robot, the baselines the first "
                f"{previous['config']['per_robot']} of them, and learned_over_oracle divides the two rates"
                if previous is not None and cfg.per_robot > previous["config"]["per_robot"] else "")
             + "".join(f". {p} with each model alone: "
                       + ", ".join(f"{report['per_model'][m][p]['success']:.0%}" for m in models)
                       + " (the first model's GIFs)" for p in learned if len(models) > 1)
             + f". GIFs (goal green, object blue, the agent's belief red, plan yellow): {gif_list}")
    write_results("planning", summary, {"timing": timing, "timing_command": timing_command, "control": report},
                  table, notes)


if __name__ == "__main__":
    main()
