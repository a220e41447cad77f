"""How objects move in the lab's pushing exploration, per shape: pushed, or rolling on alone?

Run: python benchmarks/bench_object_motion.py [--per-robot 20] [--rolling 0.0001,0.01] [--data DIR,...]

For each rolling friction (MuJoCo's third friction coefficient, metres: the rolling torque
per unit of normal force), collects ``--per-robot`` pushing trajectories per robot with the
exploration recipe of round 16 (push 0.35, leave 0.2, graze 0.3, camera ``workspace-top``),
the same seeds for every value, and counts per object shape:
- the object's path on the table (cm);
- its moving steps (more than 3 mm in one 0.1 s control step);
- its moving steps while the tool's point is more than 8 cm from the object's centre: motion
  that the tool did not cause in that step, which nothing in the frame foretells.
0.0001 is the rolling friction before round 17 (the lab ran condim 4, where rolling friction
is ignored; with condim 6 a coefficient of 0.0001 m is as good as none); everything else is
the lab as it is, so capsules lie on their side in both rows. The lab's value is
``robonet.sim.scene.OBJECT_FRICTION``. ``--data`` counts the same in pushing folders already
collected (every ``--every``-th file), e.g. an earlier data version. Writes benchmarks/results/object_motion.json and
docs/benchmarks/object_motion.md.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np
from common import markdown_table, write_results

import robonet.control.push_data as push_data
import robonet.format.hdf5 as hdf5
import robonet.sim.scene as scene
from robonet.flags import comma_list

SHAPES = ("box", "cylinder", "sphere", "capsule", "ellipsoid")
MOVING_M = 0.003
AWAY_M = 0.08


def shape_motion(folder: Path, every: int = 1) -> dict[str, dict[str, list[float]]]:
    """Per shape, per object of every ``every``-th file in ``folder``: path (m), moving steps,
    moving steps away from the tool."""
    out: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    paths = sorted(folder.glob("*.hdf5"))[::every]
    if not paths:
        raise SystemExit(f"{folder}: no trajectory files")
    for path in paths:
        with hdf5.open(path) as f:
            poses, tool = f.env_array("object_poses"), f.env_array("eef_pose")
            classes = list(f.metadata["object_classes"])
        for k, name in enumerate(classes):
            xy = poses[:, k, :2]
            step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
            moving = step > MOVING_M
            away = np.linalg.norm(tool[:-1, :2] - xy[:-1], axis=1) > AWAY_M
            row = out[str(name).rsplit("_", 1)[-1]]
            row["path"].append(float(step.sum()))
            row["moving"].append(int(moving.sum()))
            row["alone"].append(int((moving & away).sum()))
    return out


def collect(rolling: float, robots: list[str], per_robot: int, root: Path) -> Path:
    # One process, so that the changed coefficient holds where the scenes are compiled, and
    # none of the scenes it compiled for another value.
    scene.OBJECT_FRICTION = (*scene.OBJECT_FRICTION[:2], rolling)
    push_data._scenes.clear()
    folder = root / f"rolling{rolling:g}"
    push_data.collect_push_data(folder, robots, per_robot, workers=1, progress=True, cameras=("workspace-top",),
                                push_p=0.35, leave_p=0.2, graze_p=0.3)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=comma_list, default=["sawyer", "panda", "widowx"])
    parser.add_argument("--per-robot", type=int, default=20)
    parser.add_argument("--rolling", type=lambda s: [float(v) for v in comma_list(s)], default=[0.0001, 0.01])
    parser.add_argument("--data", type=comma_list, default=[], help="pushing folders to count as they are")
    parser.add_argument("--every", type=int, default=8, help="with --data: every N-th file")
    args = parser.parse_args()
    lab = scene.OBJECT_FRICTION[2]
    rows, detail, summary = [], {}, {}

    def count(label: str, key: str, stats: dict[str, dict[str, list[float]]]) -> None:
        detail[label] = {s: dict(stats[s]) for s in SHAPES if s in stats}
        for shape in SHAPES:
            if shape in stats:
                s = stats[shape]
                rows.append([label, shape, len(s["path"]), f"{np.median(s['path']) * 100:.1f}",
                             f"{np.mean(s['moving']):.1f}", f"{np.mean(s['alone']):.1f}"])
        round_shapes = [stats[shape] for shape in ("sphere", "capsule", "ellipsoid") if shape in stats]
        if round_shapes:
            summary[f"alone_steps_round_shapes_{key}"] = float(np.mean([v for s in round_shapes for v in s["alone"]]))
            paths = [v for s in round_shapes for v in s["path"]]
            summary[f"path_cm_round_shapes_{key}"] = float(np.median(paths) * 100)
        if "box" in stats:
            summary[f"alone_steps_box_{key}"] = float(np.mean(stats["box"]["alone"]))

    for folder in args.data:
        name = Path(folder).name  # push-data-vN-...: keyed by its version
        key = name.split("-")[2] if name.startswith("push-data-") else name
        count(name, key, shape_motion(Path(folder), args.every))
    with tempfile.TemporaryDirectory() as tmp:
        for rolling in args.rolling:
            count(f"rolling {rolling:g}", "lab" if rolling == lab else f"rolling_{rolling:g}",
                  shape_motion(collect(rolling, args.robots, args.per_robot, Path(tmp))))
    table = markdown_table(["data", "shape", "objects", "median path (cm)", "moving steps",
                            f"... with the tool > {AWAY_M * 100:.0f} cm away"], rows)
    print(table)
    write_results("object_motion", summary, {"per_data": detail, "lab_rolling": lab, "robots": args.robots,
                                             "per_robot": args.per_robot, "moving_m": MOVING_M, "away_m": AWAY_M},
                  table, notes="Steps of 0.1 s, 30 per trajectory; 'lab' is robonet.sim.scene.OBJECT_FRICTION.")


if __name__ == "__main__":
    main()
