"""Do an ensemble's models disagree where the planner's pushes fool them?

Run: python benchmarks/bench_disagreement.py --ckpt A.pt[,B.pt,...] --episodes DIR[,DIR...]

A pessimistic planner (``--disagreement``, docs/models.md round 12) charges for the spread of
its models' costs, so it can only avoid a phantom push (a push the model imagines) where the
models disagree about it. This replays recorded episodes of a learned planner (the folders
``bench_train.py --planner-data`` writes, ``planner-data-*``) open-loop through each model
from the episode's first two frames, with a designated pixel on the object, and compares the
models' object pixels after ``--steps`` planner actions with the truth and with each other.
A phantom push here is an episode whose object stayed within 0.5 px while the models' mean
moved it more than 2 px. With one checkpoint it screens that model alone: how far it moves
still objects on a planner's pushes (the spread is then zero). Writes
benchmarks/results/disagreement.json and docs/benchmarks/disagreement.md.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch
from common import markdown_table, trajectory_files, write_results

import robonet.format.hdf5 as hdf5
from robonet.control.learned import EnsemblePredictor, checkpoint_list, load_predictor
from robonet.data.tracks import pixel_tracks
from robonet.flags import comma_list
from robonet.planning import expected_pixels, point_maps
from robonet.progress import progress_bar

STILL_PX, PHANTOM_PX, MOVED_PX = 0.5, 2.0, 2.0


def replay(path: Path, ensemble: EnsemblePredictor, names: list[str], steps: int) -> dict | None:
    """One episode's figures, or None where the object's pixel is not tracked at the start or
    the end (hidden behind the arm, or out of view)."""
    size = ensemble.image_size
    with hdf5.open(path) as f:
        tracks, length = pixel_tracks(f, size), f.T
        if tracks is None or length < steps + 2:
            return None
        (points, valid), t0 = tracks, 1  # step 0 is the task's still step; the planner acts from 1
        if not (valid[t0, 0, 1] and valid[t0 + steps, 0, 1]):
            return None
        frames = torch.from_numpy(f.frames(0, 0, t0 + 1, size=size)).permute(0, 3, 1, 2).float() / 255
        actions = torch.from_numpy(f.actions[:, :4]).float()
    start, true = points[t0, 0, 1], points[t0 + steps, 0, 1]
    maps = point_maps(torch.from_numpy(start[None]), size)[None]
    with torch.no_grad():
        out = ensemble.predict(frames[None], actions[None, :t0], actions[None, t0:t0 + steps], pixel_maps=maps)
    each = expected_pixels(out.member_maps[:, 0, -1, 0]).numpy()  # (K, 2): each model's object pixel at the end
    mean = each.mean(0)
    return {"file": path.name, "folder": path.parent.name, "true_px": float(np.linalg.norm(true - start)),
            "mean_moved_px": float(np.linalg.norm(mean - start)), "mean_error_px": float(np.linalg.norm(mean - true)),
            "spread_px": float(np.linalg.norm(each - mean, axis=1).mean()),
            **{f"{name}_error_px": float(np.linalg.norm(p - true)) for name, p in zip(names, each, strict=True)}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True, help="the ensemble's checkpoints, comma-separated (or one model)")
    parser.add_argument("--episodes", type=comma_list, required=True,
                        help="folders of recorded planner episodes (bench_train.py --planner-data), comma-separated")
    parser.add_argument("--steps", type=int, default=8, help="planner actions replayed")
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    ckpts = checkpoint_list(args.ckpt)
    if not ckpts:
        raise SystemExit("--ckpt: name at least one checkpoint")
    files = trajectory_files(args.episodes, "no recorded episodes (*.hdf5); bench_train.py --planner-data writes them")
    for ckpt in ckpts:
        if not Path(ckpt).is_file():
            raise SystemExit(f"{ckpt}: no such checkpoint")
    ensemble = EnsemblePredictor([load_predictor(c) for c in ckpts])
    stems = [Path(c).stem for c in ckpts]
    names = stems if len(set(stems)) == len(stems) else ckpts  # two runs' last.pt must not share a column
    rows = [r for r in (replay(p, ensemble, names, args.steps) for p in progress_bar(files, desc="episodes"))
            if r is not None]
    if not rows:
        raise SystemExit("no episode has the object's pixel tracked at its start and end")
    groups = {"all": rows,
              "object still": [r for r in rows if r["true_px"] < STILL_PX],
              "phantom pushes": [r for r in rows if r["true_px"] < STILL_PX and r["mean_moved_px"] > PHANTOM_PX],
              "object moved": [r for r in rows if r["true_px"] >= MOVED_PX]}
    keys = ["true_px", "mean_moved_px", "mean_error_px", "spread_px", *(f"{n}_error_px" for n in names)]
    stats = {g: {"episodes": len(rs), **{k: float(np.mean([r[k] for r in rs])) if rs else float("nan")
                                          for k in keys}} for g, rs in groups.items()}
    phantom = stats["phantom pushes"]
    summary = {"episodes": len(rows), "phantom_pushes": phantom["episodes"],
               "phantom_spread_px": phantom["spread_px"], "phantom_error_px": phantom["mean_error_px"],
               "phantom_spread_over_error": phantom["spread_px"] / phantom["mean_error_px"]
               if phantom["episodes"] else float("nan"),
               "spread_error_correlation": float(np.corrcoef([r["spread_px"] for r in rows],
                                                             [r["mean_error_px"] for r in rows])[0, 1])
               if len(ckpts) > 1 else float("nan")}
    table = markdown_table(["episodes", "n", *keys], [[g, s["episodes"], *(s[k] for k in keys)]
                                                      for g, s in stats.items()])
    print(table)
    notes = (f"Models: {', '.join(ckpts)}. Episodes: {', '.join(args.episodes)} ({len(files)} files, {len(rows)} "
             f"with the object tracked at the start and after {args.steps} planner actions). Pixels at "
             f"{ensemble.image_size[0]}x{ensemble.image_size[1]}. true_px: how far the object's pixel moved; "
             "mean_moved_px: how far the models' mean "
             "prediction moved it; mean_error_px: that prediction's distance from the truth; spread_px: the models' "
             f"mean distance from their mean. Object still: true_px < {STILL_PX}; phantom pushes: of those, the mean "
             f"moved it more than {PHANTOM_PX} px. A model's error on episodes it was trained on is in-sample.")
    write_results("disagreement", summary, {"groups": stats, "episodes": rows}, table, notes)


if __name__ == "__main__":
    main()
