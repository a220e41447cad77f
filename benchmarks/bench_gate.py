"""How well does a model's contact gate tell the steps that move an object from those that do not?

Run: python benchmarks/bench_gate.py --ckpt RUN/last.pt [--split test] [--batches 8]

A model trained with ``--gate-weight`` (docs/models.md, round 13) moves each designated
pixel's map only by its gate's share. On clips of the run's own held-out split (the data its
``train_config`` names), this compares the objects' gates with whether the simulator moved
each object more than ``GATE_MOVED_PX`` in each predicted step, teacher-forced (the model
sees the true frames) and closed loop (its own, as a planner's model does): the area under
the ROC curve (0.5 is chance), the mean gate on still and moving steps, and how often the
gate is on the right side of one half. The onset column scores the gate only on steps whose
object was still in the step before: does it call the steps where contact begins, the part
that the object's own motion cannot tell (docs/models.md, round 13)? Writes
benchmarks/results/gate.json and docs/benchmarks/gate.md.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch
from common import markdown_table, roc_auc, write_results
from torch.utils.data import DataLoader

from robonet.errors import RoboNetError
from robonet.models.loading import load_model
from robonet.train.config import GATE_MOVED_PX, TrainConfig
from robonet.train.datasets import datasets
from robonet.train.video_task import clip_tensors, tracked_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True, help="a training checkpoint of a model with a contact gate")
    parser.add_argument("--split", default="test", choices=("train", "val", "test"))
    parser.add_argument("--batches", type=int, default=8, help="batches of 16 clips")
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    if not Path(args.ckpt).is_file():
        raise SystemExit(f"{args.ckpt}: no such checkpoint")
    model, state = load_model(args.ckpt)
    if model.map_gate is None:
        raise SystemExit(f"{args.ckpt}: the model has no contact gate (trained without --gate-weight)")
    if "train_config" not in state:
        raise SystemExit(f"{args.ckpt}: weights only; the gate is scored on its run's data, named by a training "
                         "checkpoint's train_config")
    cfg = TrainConfig.from_dict(state["train_config"])
    try:
        clips = datasets(cfg, names=(args.split,), progress=False)[args.split]
    except RoboNetError as e:
        raise SystemExit(f"{args.ckpt}: its run's data: {e}") from None
    loader = DataLoader(clips, batch_size=16, shuffle=True, generator=torch.Generator().manual_seed(0))
    n = model.config.context_frames
    rows, modes = [], {}
    for mode, truth in (("teacher-forced", 1.0), ("closed loop", 0.0)):
        gates, moved, onset = [], [], []
        for i, batch in enumerate(loader):
            if i >= args.batches:
                break
            frames, actions, _ = clip_tensors(batch, torch.device("cpu"))
            tracked = tracked_points(batch, n, torch.device("cpu"))
            if tracked is None:
                continue
            with torch.no_grad():
                out = model(frames, actions, ground_truth_prob=truth, pixel_maps=tracked.start_maps(frames.shape[-2:]))
            for kept, values in zip((gates, moved, onset), tracked.object_gates(out.map_gate), strict=True):
                kept.append(values.numpy())
        if not gates:
            raise SystemExit(f"{args.ckpt}: no clip of the {args.split} split carries object tracks")
        g, y, after_still = np.concatenate(gates), np.concatenate(moved), np.concatenate(onset)
        modes[mode] = {"object_steps": int(len(g)), "moving_share": float(y.mean()), "auc": roc_auc(g, y),
                       "onset_auc": roc_auc(g[after_still], y[after_still]),
                       "onset_steps": int(y[after_still].sum()), "after_still_steps": int(after_still.sum()),
                       "still_gate_mean": float(g[~y].mean()), "moving_gate_mean": float(g[y].mean()),
                       "still_right": float((g[~y] <= 0.5).mean()), "moving_right": float((g[y] > 0.5).mean())}
        m = modes[mode]
        rows.append([mode, m["object_steps"], m["moving_share"], m["auc"],
                     f"{m['onset_auc']:.3f} ({m['onset_steps']} of {m['after_still_steps']})", m["still_gate_mean"],
                     m["moving_gate_mean"], m["still_right"], m["moving_right"]])
    table = markdown_table(["rollout", "object steps", "moving share", "ROC AUC", "onset ROC AUC (onsets of steps)",
                            "gate, still steps", "gate, moving steps", "right, still", "right, moving"], rows)
    print(table)
    closed, forced = modes["closed loop"], modes["teacher-forced"]
    summary = {"object_gate_auc": closed["auc"], "object_gate_auc_teacher_forced": forced["auc"],
               "onset_gate_auc": closed["onset_auc"], "onset_gate_auc_teacher_forced": forced["onset_auc"],
               "still_gate_mean": closed["still_gate_mean"], "moving_gate_mean": closed["moving_gate_mean"]}
    notes = (f"Model: {args.ckpt}. Clips: {args.batches} batches of 16 from the {args.split} split of {cfg.data}. "
             f"A step moves an object when its tracked pixel moved more than {GATE_MOVED_PX} px (at "
             f"{cfg.img_size[0]}x{cfg.img_size[1]}); only objects tracked at both ends of a step count.")
    write_results("gate", summary, modes, table, notes)


if __name__ == "__main__":
    main()
