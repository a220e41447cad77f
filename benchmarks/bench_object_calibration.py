"""How an object model errs on labelled pushes: the first step's direction and length, and how errors grow.

Run: python benchmarks/bench_object_calibration.py --ckpt CKPT --samples FOLDER [FOLDER ...]

FOLDERs are ``robonet object collect`` samples the model was not trained on; the most telling
are its own planner's episodes (``--ckpt`` collections: the sequences its last CEM iteration
sampled at every decision, labelled by the simulator). The first step is the one the planner
executes: its predicted displacement is compared with the true one in length (ratio) and
direction (cosine), binned by how far the object really moved, with the share of real pushes
the model misses and of still objects it moves. Then each step's error along the whole
sequence, open loop. Writes benchmarks/results/object_calibration.json (``ROBONET_RESULTS_SUFFIX``
for others).
"""

from __future__ import annotations

import argparse

import torch
from common import markdown_table, write_results

from robonet.data.object_samples import load_folders
from robonet.errors import RoboNetError
from robonet.models.loading import load_model
from robonet.models.object_motion import ObjectMotionModel
from robonet.train.object_motion import predict_tracks

MOVING_PX, MISSED_PX, STILL_PX = 0.5, 0.3, 0.2  # a step that moves; a prediction that does not; a still object
BINS = ((0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, float("inf")))



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True, help="one object model's checkpoint")
    parser.add_argument("--samples", required=True, nargs="+", help="folders robonet object collect wrote")
    args = parser.parse_args()
    try:
        model = load_model(args.ckpt)[0]
        if not isinstance(model, ObjectMotionModel):
            raise SystemExit(f"{args.ckpt}: a {type(model).__name__}, not one object model")
        samples = load_folders(args.samples)
    except (RoboNetError, OSError, ValueError) as e:
        raise SystemExit(f"bench_object_calibration.py: {e}") from None
    start, footprints, glimpse, track = samples.tensors()
    path = predict_tracks(model, start, footprints, glimpse)
    true, pred = track[:, 0] - start, path[:, 0] - start
    true_len, pred_len = true.norm(dim=-1), pred.norm(dim=-1)
    cos = (true * pred).sum(-1) / (true_len * pred_len).clamp_min(1e-6)
    moving = true_len > MOVING_PX
    unit = true[moving] / true_len[moving, None]
    error = (pred - true)[moving]
    along = (error * unit).sum(-1)
    across = error[:, 1] * unit[:, 0] - error[:, 0] * unit[:, 1]
    rows, bins = [], {}
    for lo, hi in BINS:
        s = (true_len >= lo) & (true_len < hi)
        if not s.any():
            continue
        name = f"{lo:g}-{hi:g} px"
        bins[name] = {"n": int(s.sum()), "length_ratio": float((pred_len[s] / true_len[s]).median()),
                      "cos": float(cos[s].median()), "error_px": float((pred - true)[s].norm(dim=-1).median())}
        rows.append([name, *bins[name].values()])
    summary = {
        "first_step_length_ratio": float((pred_len[moving] / true_len[moving]).median()),
        "first_step_cos": float(cos[moving].median()),
        "first_step_error_px": float(error.norm(dim=-1).median()),
        "first_step_true_px": float(true_len[moving].median()),
        "first_step_error_along_px": float(along.median()),
        "first_step_error_across_abs_px": float(across.abs().median()),
        "missed_pushes": float(((true_len > 1) & (pred_len < MISSED_PX)).sum() / max(int((true_len > 1).sum()), 1)),
        "phantom_pushes": float(((true_len < STILL_PX) & (pred_len > MOVING_PX)).sum()
                                / max(int((true_len < STILL_PX).sum()), 1)),
        "moving_share": float(moving.float().mean()),
    }
    pushed = torch.from_numpy(samples.moved())
    by_step = [{"step": t + 1, "error_px": float((path[:, t] - track[:, t]).norm(dim=-1)[pushed].median()),
                "true_px": float((track[:, t] - start).norm(dim=-1)[pushed].median())}
               for t in range(track.shape[1])] if pushed.any() else []
    table = (markdown_table(["first step, true motion", "n", "predicted / true length", "cosine", "error px"], rows)
             + "\n\nOpen loop, samples whose object moved (median):\n\n"
             + markdown_table(["step", "error px", "true motion from the start px"],
                              [[r["step"], r["error_px"], r["true_px"]] for r in by_step]))
    print(table)
    print("; ".join(f"{k} {v:.3g}" for k, v in summary.items()))
    notes = (f"Model {args.ckpt}; samples {', '.join(args.samples)} ({len(samples)}, digest "
             f"{samples.digest()[:16]}). Pixels at 48x64. A first step 'moves' if the object went over {MOVING_PX} px; "
             f"a missed push is one over 1 px predicted under {MISSED_PX} px; a phantom, a still object (under "
             f"{STILL_PX} px) predicted to move over {MOVING_PX} px.")
    write_results("object_calibration", summary, {"bins": bins, "by_step": by_step,
                                                  "samples": len(samples), "digest": samples.digest()}, table, notes)


if __name__ == "__main__":
    main()
