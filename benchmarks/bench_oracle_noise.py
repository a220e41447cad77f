"""The simulator oracle when it knows the object only nearly: what a push known to a pixel's fraction leaves.

Run: python benchmarks/bench_oracle_noise.py [--levels 1:5,3:15] [--reference planning_object_pushpath.json]
     [--learned planning_object_ens10_ensemble.json,planning_object_ens10.json]

The learned planners are scored against an oracle that simulates the true scene. This one
plans on the same tasks with the same planner and cost (the reference's, whose oracle row is
the level 0), but its simulation starts each decision with the object moved by a Gaussian
draw of MM millimetres in x and y and turned by one of DEG degrees (``--levels MM:DEG,...``;
``robonet bench push --oracle-noise-mm MM --oracle-noise-deg DEG``). At 48x64 a pixel of the
``workspace-top`` camera is about 1.06 cm on the table where the objects start (docs/models.md,
round 33), so 1 mm and 5 degrees is a small part of what a 9x9 glimpse can tell of an object's
outline, and 11 mm is about a pixel. The learned rows named are scored on the
same tasks (their first ``--tasks`` per robot), beside it. Writes
``benchmarks/results/oracle_noise.json`` (summary: ``oracle_success`` and one
``oracle_success_MMmm_DEGdeg`` per level, the learned rows' ``*_success`` on these tasks) and
a bar chart. A level that file already holds for the same tasks and planner is kept, not planned again.
``--fixed`` draws each episode's noise once instead of at every decision (its keys end ``_fixed``;
``ROBONET_RESULTS_SUFFIX`` keeps such a run apart).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

from common import RESULTS, bar_chart, markdown_table, suffixed, write_results
from paired_rows import config_of, control_of, per_task, resolve, same_tasks

from robonet.control.push_benchmark import run_control_benchmark
from robonet.control.push_config import ControlBenchConfig
from robonet.planning.optimizer import PlannerConfig


def levels(text: str) -> list[tuple[float, float]]:
    try:
        pairs = [tuple(float(v) for v in item.split(":")) for item in text.split(",") if item.strip()]
    except ValueError:
        pairs = []
    if not pairs or any(len(p) != 2 or min(p) < 0 for p in pairs):
        raise argparse.ArgumentTypeError(f"expected MM:DEG pairs >= 0, comma-separated (e.g. 1:5,3:15), got {text!r}")
    return pairs  # type: ignore[return-value]


def reference_config(name: str) -> tuple[ControlBenchConfig, dict]:
    """The reference run's benchmark config (its oracle's planner and cost, its tasks) and report."""
    path = RESULTS / name
    try:
        control = json.loads(path.read_text())["detail"]["control"]
    except (OSError, ValueError, KeyError) as e:
        raise SystemExit(f"--reference: {path} is no bench_planning.py result ({e})") from None
    saved = control["config"]
    known = {f.name for f in dataclasses.fields(ControlBenchConfig)}
    values = {k: v for k, v in saved.items() if k in known}
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    for planner in ("oracle", "learned"):
        values[planner] = PlannerConfig(**{k: tuple(v) if isinstance(v, list) else v
                                           for k, v in saved[planner].items()})
    return ControlBenchConfig(**values), control


def success_on(name: str, reference: dict, tasks: set[str]) -> float:
    """A learned row's success over ``tasks`` of the ``reference`` run (each task its models' mean)."""
    control = control_of(resolve(name), "learned")
    differ = same_tasks(control, reference)
    if differ:
        raise SystemExit(f"--learned: {name} differs from the reference in {', '.join(differ)}: not the same tasks")
    kept = [success for task, (success, _) in per_task(control, "learned").items() if task in tasks]
    if not kept:
        raise SystemExit(f"--learned: {name} planned none of these tasks")
    return sum(kept) / len(kept)


def kept_runs(config: dict, wanted: list[tuple[float, float]], fixed: bool) -> dict[str, dict]:
    """The levels an earlier run of this script planned on the same tasks with the same planner:
    a level of 30 tasks costs 10-15 minutes of physics on 2 cores, so a new level adds to them."""
    path = RESULTS / f"{suffixed('oracle_noise')}.json"
    try:
        detail = json.loads(path.read_text())["detail"]
    except (OSError, ValueError, KeyError):
        return {}
    saved = config_of(detail)
    if {k: v for k, v in saved.items() if k != "out"} != {k: v for k, v in config.items() if k != "out"}:
        return {}
    keys = {key(mm, deg, fixed) for mm, deg in wanted}
    return {k: r for k, r in detail.get("runs", {}).items() if k in keys}


def key(mm: float, deg: float, fixed: bool = False) -> str:
    return f"oracle_success_{mm:g}mm_{deg:g}deg{'_fixed' if fixed else ''}".replace(".", "p")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--levels", type=levels, default=levels("1:5,3:15"), help="MM:DEG pairs, comma-separated")
    parser.add_argument("--reference", default="planning_object_pushpath.json",
                        help="results in benchmarks/results whose tasks, oracle and cost to use")
    parser.add_argument("--learned", default="planning_object_ens10_ensemble.json,planning_object_ens10.json",
                        help="comma-separated results whose learned rows to score on the same tasks")
    parser.add_argument("--fixed", action="store_true",
                        help="each episode's noise drawn once, not at every decision: an error that repeats")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    cfg, reference = reference_config(args.reference)
    if "oracle" not in reference["policies"]:
        raise SystemExit(f"--reference: {args.reference} ran no oracle")
    cfg = dataclasses.replace(cfg, policies=("oracle",), workers=args.workers)
    tasks = {t.name for t in cfg.tasks()}
    # refused before the physics, not after
    learned = {Path(name).stem: success_on(name, reference, tasks) for name in args.learned.split(",") if name}
    rows = [["reference oracle (exact)", 0.0, 0.0, reference["policies"]["oracle"]["success"],
             reference["policies"]["oracle"]["final_distance_cm"], reference["policies"]["oracle"]["tasks"]]]
    summary: dict[str, float] = {"oracle_success": reference["policies"]["oracle"]["success"]}
    config = json.loads(json.dumps(dataclasses.asdict(cfg)))
    runs = kept_runs(config, args.levels, args.fixed)
    began = time.time()
    for mm, deg in args.levels:
        name = key(mm, deg, args.fixed)
        if name in runs:
            report = runs[name]
            print(f"{name}: kept from {RESULTS / suffixed('oracle_noise')}.json (the same tasks and planner)")
        else:
            out = tempfile.mkdtemp(prefix="robonet-oracle-noise-")
            report = run_control_benchmark(dataclasses.replace(cfg, oracle_noise_mm=mm, oracle_noise_deg=deg,
                                                               oracle_noise_fixed=args.fixed, out=out))
        oracle = report["policies"]["oracle"]
        summary[name] = oracle["success"]
        runs[name] = report
        how = "for the whole episode" if args.fixed else "at every decision"
        rows.append([f"oracle, object off by {mm:g} mm and {deg:g} deg {how}", mm, deg, oracle["success"],
                     oracle["final_distance_cm"], oracle["tasks"]])
        print(rows[-1], flush=True)
    for stem, success in learned.items():
        summary[f"{stem}_success"] = success
        rows.append([f"learned: {stem}", "", "", success, "", len(tasks)])
    table = markdown_table(["planner", "position s.d., mm", "yaw s.d., deg", "success", "final distance, cm",
                            "tasks"], rows)
    print(table)
    bar_chart("oracle_noise", [r[0] for r in rows], {"success": [float(r[3]) for r in rows]}, "success")
    detail = {"reference": args.reference, "config": config, "levels": args.levels,
              "minutes": (time.time() - began) / 60,
              "runs": {k: {"policies": r["policies"], "per_robot": r["per_robot"], "episodes": r["episodes"]}
                       for k, r in runs.items()}}
    write_results("oracle_noise", summary, detail, table)


if __name__ == "__main__":
    main()
