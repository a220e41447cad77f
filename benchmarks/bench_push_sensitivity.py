"""How precisely can a push be predicted at 48x64? Two measurements of the lab's physics.

Run: python benchmarks/bench_push_sensitivity.py --samples DIR [--tasks 3] [--camera workspace-top]

1. Near-identical paths. Within each start of ``robonet object collect`` (DIR), every pair of
   sampled sequences whose commanded footprints stay within d px of each other at every step
   (and whose lowness differs by under 0.1), at least one of which moves the object: how far
   apart they leave it. A model that sees the footprints to the pixel cannot be more precise
   than the physics is smooth at that scale.
2. A nudged object. On the benchmark's first decisions (tasks of seed 0), the oracle's sampled
   sequences rolled out again with the object moved 0.5 mm (about 0.08 px) in each of four
   directions: how far the pushed objects' end points move. That is the part no model of the
   image can know.

Writes benchmarks/results/push_sensitivity.json and docs/benchmarks/push_sensitivity.md.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
from common import markdown_table, write_results

from robonet.control.candidates import first_decision
from robonet.control.oracle import SimOracle
from robonet.control.push_config import push_planner
from robonet.control.tasks.push import PushScene, push_tasks
from robonet.data.object_samples import PATTERN, STILL_PX, MotionSamples, sample_files
from robonet.progress import progress_bar
from robonet.sim.names import robot_list

BANDS = ((0.5, 1.0), (1.0, 2.0), (2.0, 4.0))  # px: how far apart two paths are at their worst step
NUDGE_M = 5e-4


def path_pairs(starts: list[MotionSamples]) -> list[dict[str, float]]:
    """The pairs of ``starts`` (each the samples of one start, as each file holds them)."""
    ends = {band: [] for band in BANDS}
    for s in starts:
        path, low = s.footprints[:, 1:, :2], s.footprints[:, 1:, 2]
        gap = np.abs(path[:, None] - path[None]).max(axis=(2, 3))
        low_gap = np.abs(low[:, None] - low[None]).max(axis=2)
        moved = s.moved()
        apart = np.linalg.norm(s.track[:, None, -1] - s.track[None, :, -1], axis=-1)
        i, j = np.triu_indices(len(s), 1)
        keep = (moved[i] | moved[j]) & (low_gap[i, j] < 0.1)
        for lo, hi in BANDS:
            ends[(lo, hi)] += apart[i, j][keep & (gap[i, j] >= lo) & (gap[i, j] < hi)].tolist()
    return [{"paths_apart_px": f"{lo:g}-{hi:g}", "pairs": len(v), "ends_apart_median_px": float(np.median(v)),
             "ends_apart_mean_px": float(np.mean(v)), "ends_apart_over_2px": float(np.mean(np.array(v) > 2))}
            for (lo, hi), v in ends.items() if v]


def nudged(task) -> dict[str, float]:
    import mujoco  # here, after robonet.sim has chosen the headless GL backend

    scene = PushScene(task)
    try:
        _, candidates = first_decision(scene, push_planner())
        robot, sequences = scene.robot, torch.from_numpy(candidates.sequences)
        oracle = SimOracle(robot, [scene.body], scene.matrix, scene.plan_size)
        start = robot.get_state()
        address = robot.model.jnt_qposadr[robot.model.body_jntadr[scene.body]]
        ends = []
        for dx, dy in ((NUDGE_M, 0), (-NUDGE_M, 0), (0, NUDGE_M), (0, -NUDGE_M)):
            robot.set_state(start)
            robot.data.qpos[address : address + 2] += (dx, dy)
            mujoco.mj_forward(robot.model, robot.data)
            ends.append(oracle.predict(None, None, sequences).pixels[:, -1, 0])
        robot.set_state(start)
        base = candidates.pixels[:, -1, 0]
        pushed = np.linalg.norm(base - scene.object_pixel()[0], axis=-1) >= STILL_PX
    finally:
        scene.close()
    moved = np.linalg.norm(np.stack(ends) - base[None], axis=-1).mean(0)[pushed]
    return {"task": task.name, "pushing_samples": int(pushed.sum()), "moved_median_px": float(np.median(moved)),
            "moved_over_2px": float(np.mean(moved > 2))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", required=True, help="a folder robonet object collect wrote")
    parser.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx")
    parser.add_argument("--tasks", type=int, default=3, help="per robot, for the nudged object")
    parser.add_argument("--camera", default="workspace-top")
    args = parser.parse_args()
    files = sample_files(args.samples)
    if not files:
        raise SystemExit(f"{args.samples}: no {PATTERN} (robonet object collect makes them)")
    if args.tasks < 1:
        parser.error("--tasks must be >= 1")
    torch.set_num_threads(os.cpu_count() or 1)
    pairs = path_pairs([MotionSamples.load(p) for p in files])
    tasks = push_tasks(args.robots, args.tasks, cameras=(args.camera,))
    rows = [nudged(t) for t in progress_bar(tasks, desc="nudged objects", unit="task")]
    summary = {"ends_apart_median_px_paths_1_2px": next(r["ends_apart_median_px"] for r in pairs
                                                         if r["paths_apart_px"] == "1-2"),
               "nudge_moved_median_px": float(np.median([r["moved_median_px"] for r in rows])),
               "nudge_moved_over_2px": float(np.mean([r["moved_over_2px"] for r in rows])),
               "starts": len(files), "tasks": len(rows)}
    table = (markdown_table(list(pairs[0]), [list(r.values()) for r in pairs]) + "\n\n"
             + markdown_table(list(rows[0]), [list(r.values()) for r in rows]))
    print(table)
    notes = (f"Samples: {args.samples} ({len(files)} starts). First table: pairs of sampled sequences of one start "
             "whose commanded footprints are at most the band apart at their worst step (lowness within 0.1), at "
             f"least one moving the object {STILL_PX} px or more, and how far apart they leave it. Second: the "
             f"benchmark's first decisions (camera {args.camera}), the oracle's samples rolled out again with the "
             f"object moved {NUDGE_M * 1000:g} mm each way (four rollouts); the mean shift of each pushing sample's "
             "end point.")
    write_results("push_sensitivity", summary, {"path_pairs": pairs, "nudged": rows}, table, notes)


if __name__ == "__main__":
    main()
