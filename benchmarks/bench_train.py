"""Held-out prediction quality after a fixed CPU budget of `base` training on the simulated lab.

Run: python benchmarks/bench_train.py [--minutes 60] [--n-traj 2000]

Collects (or reuses) the simulated collection, builds its 48x64 frame cache, measures the
step time, sets the step count (and the scheduled-sampling k) to fit the budget, trains
`base` until the budget ends, then evaluates on the held-out test split: PSNR/SSIM at
predicted steps 1, 5 and 10 against copy-last-frame. Writes benchmarks/results/train.json
and merges `psnr_gain_step10_db` into the summary of benchmarks/results/model.json.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import torch
from common import RESULTS, markdown_table, write_results

from robonet.catalog import Catalog
from robonet.data import FrameCache
from robonet.sim import collect_dataset
from robonet.train import TrainConfig, train
from robonet.train.evaluate import evaluate

ROBOTS = ("sawyer", "panda", "kuka", "baxter", "ur5e", "widowx")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--n-traj", type=int, default=2000)
    parser.add_argument("--batch-size", type=int, default=16)
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    data = Path(tempfile.gettempdir()) / f"robonet-bench-sim-{args.n_traj}"
    t0 = time.time()
    collect_dataset(data, robots=ROBOTS, n_per_robot=-(-args.n_traj // len(ROBOTS)), seed=0, workers=2,
                    cams=1, image_size=(96, 128), steps=30, progress=True)
    collect_s = time.time() - t0
    cat = Catalog.build(data)
    FrameCache.build(cat, (48, 64))
    out = Path(tempfile.gettempdir()) / "robonet-bench-train"
    probe = TrainConfig(data=str(data), out=str(out / "probe"), model="base", steps=20, batch_size=args.batch_size,
                        val_every=10**9, checkpoint_every=10**9, gif_every=10**9, cache=True)
    t1 = time.time()
    train(probe, resume=False)
    step_s = (time.time() - t1) / 20
    # The budget, not a step count, ends the run and drives both schedules; the probe only
    # sizes the logging intervals.
    expected = max(int(args.minutes * 60 / step_s), 50)
    cfg = TrainConfig(data=str(data), out=str(out / "base"), model="base", steps=10**7,
                      batch_size=args.batch_size, val_every=max(expected // 10, 1),
                      checkpoint_every=max(expected // 10, 1), gif_every=max(expected // 4, 1),
                      schedule_k=100.0, cache=True, budget_minutes=args.minutes)
    t2 = time.time()
    ckpt = train(cfg, resume=False)
    train_s = time.time() - t2
    done = int(torch.load(ckpt, weights_only=False)["step"])
    result = evaluate(ckpt, split="test")
    per = result["per_step"]
    rows = [[t, per["psnr"][t - 1], per["copy_last_psnr"][t - 1], per["ssim"][t - 1], per["copy_last_ssim"][t - 1]]
            for t in (1, 5, 10)]
    table = markdown_table(["predicted step", "PSNR model", "PSNR copy-last", "SSIM model", "SSIM copy-last"], rows)
    print(table)
    gain = per["psnr"][9] - per["copy_last_psnr"][9]
    summary = {"psnr_gain_step10_db": gain, "psnr_gain_step1_db": per["psnr"][0] - per["copy_last_psnr"][0],
               "ssim_gain_step10": per["ssim"][9] - per["copy_last_ssim"][9], "train_steps": done,
               "train_minutes": train_s / 60, "trajectories": len(cat), "test_clips": result["clips"]}
    detail = {"collect_s": collect_s, "probe_step_s": step_s, "expected_steps": expected, "schedule_k": cfg.schedule_k,
              "batch_size": args.batch_size, "evaluation": result}
    notes = (f"`base` trained for {train_s / 60:.1f} minutes ({done} steps of batch {args.batch_size}) on "
             f"{len(cat)} simulated trajectories (six robots, one 96x128 camera, cached at 48x64); "
             f"evaluated closed-loop on the {result['clips']} clips of the held-out test split.")
    write_results("train", summary, detail, table, notes)
    model_json = RESULTS / "model.json"
    if model_json.exists():
        payload = json.loads(model_json.read_text())
        payload["summary"]["psnr_gain_step10_db"] = gain
        model_json.write_text(json.dumps(payload, indent=2) + "\n")


if __name__ == "__main__":
    main()
