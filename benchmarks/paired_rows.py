"""Two planning rows compared task by task: success and final distance, with paired standard errors.

Run: python benchmarks/paired_rows.py A B [--policy learned]

A and B are results of bench_planning.py (names in benchmarks/results, or paths) planned on the
same tasks. A row of several models (``--each``) counts each task as its models' mean. Between
rows of 150 tasks a difference of 3-5 points is within noise: the paired standard error is
what tells (docs/models.md, round 31).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

from common import RESULTS

from robonet.control.push_config import ControlBenchConfig

# What makes two runs' tasks of one name the same task: the scene, the camera, the goal.
TASK_FIELDS = ("robots", "seed", "steps", "camera", "goal_distance", "radius")


def control_of(path: Path, policy: str) -> dict:
    try:
        control = json.loads(path.read_text())["detail"]["control"]
        control["episodes"][policy]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise SystemExit(f"{path}: no {policy!r} episodes of bench_planning.py ({e})") from None
    return control


def config_of(control: dict) -> dict:
    """A run's saved benchmark config as plain JSON values, a field added to
    :class:`ControlBenchConfig` since read as its default (as the run then had it)."""
    defaults = {f.name: f.default for f in dataclasses.fields(ControlBenchConfig)
                if f.default is not dataclasses.MISSING}
    return {**json.loads(json.dumps(defaults)), **control.get("config", {})}


def same_tasks(a: dict, b: dict) -> list[str]:
    """The task-defining config fields in which two runs differ."""
    ca, cb = config_of(a), config_of(b)
    return [k for k in TASK_FIELDS if ca.get(k) != cb.get(k)]


def per_task(control: dict, policy: str) -> dict[str, tuple[float, float]]:
    """Each task's (success rate, mean final distance in cm) over the row's models."""
    episodes = control["episodes"][policy]
    tasks: dict[str, list[tuple[float, float]]] = {}
    for e in episodes:
        tasks.setdefault(e["task"], []).append((float(e["success"]), 100 * e["final_distance"]))
    return {t: (sum(s for s, _ in v) / len(v), sum(d for _, d in v) / len(v)) for t, v in tasks.items()}


def paired(a: dict[str, tuple[float, float]], b: dict[str, tuple[float, float]]) -> dict[str, float]:
    """B minus A over their common tasks: means and standard errors of the differences."""
    common = sorted(set(a) & set(b))
    if len(common) < 2:
        raise SystemExit(f"the rows share {len(common)} tasks: they were not planned on the same tasks")
    out: dict[str, float] = {"tasks": len(common)}
    for i, name in enumerate(("success_points", "final_cm")):
        scale = 100 if i == 0 else 1
        diffs = [scale * (b[t][i] - a[t][i]) for t in common]
        mean = sum(diffs) / len(diffs)
        var = sum((d - mean) ** 2 for d in diffs) / (len(diffs) - 1)
        out[name] = mean
        out[f"{name}_se"] = math.sqrt(var / len(diffs))
        out[f"a_{name}"] = scale * sum(a[t][i] for t in common) / len(common)
        out[f"b_{name}"] = scale * sum(b[t][i] for t in common) / len(common)
    out["tasks_differing"] = sum(a[t][0] != b[t][0] for t in common)
    return out


def resolve(name: str) -> Path:
    path = Path(name)
    if path.is_file():
        return path
    path = RESULTS / (name if name.endswith(".json") else f"{name}.json")
    if not path.is_file():
        raise SystemExit(f"{name}: no such results file (here or in {RESULTS})")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--policy", default="learned")
    args = parser.parse_args()
    a, b = resolve(args.a), resolve(args.b)
    ca, cb = control_of(a, args.policy), control_of(b, args.policy)
    differ = same_tasks(ca, cb)
    if differ:
        raise SystemExit(f"{a.name} and {b.name} differ in {', '.join(differ)}: their tasks of one name are not "
                         "the same tasks")
    r = paired(per_task(ca, args.policy), per_task(cb, args.policy))
    print(f"{r['tasks']} tasks; A = {a.name}, B = {b.name}")
    print(f"success: A {r['a_success_points']:.1f}%, B {r['b_success_points']:.1f}%, "
          f"B - A {r['success_points']:+.1f} ± {r['success_points_se']:.1f} points "
          f"(success rates differ on {r['tasks_differing']} tasks)")
    print(f"final distance: A {r['a_final_cm']:.2f} cm, B {r['b_final_cm']:.2f} cm, "
          f"B - A {r['final_cm']:+.2f} ± {r['final_cm_se']:.2f} cm")


if __name__ == "__main__":
    main()
