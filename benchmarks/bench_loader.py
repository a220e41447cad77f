"""Clips per second delivered to a training loop: the original loader's way vs direct decode vs cache.

Run: python benchmarks/bench_loader.py [--sim-n 500] [--repeat 3]

15-frame clips of one random camera at 48x64, batch size 16, with 0 and 2 DataLoader
workers, on the six real samples (240x320) and on a simulated collection. The original
way (single process) reads the whole file, hashes it, decodes the whole video with
imageio and resizes every frame with OpenCV, then cuts the clip.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import h5py
import imageio.v2 as imageio
import numpy as np
import torch
from common import SAMPLES, bar_chart, markdown_table, write_results
from torch.utils.data import DataLoader, RandomSampler

from robonet.catalog import Catalog
from robonet.data import FrameCache, LoaderConfig, RoboNetDataset

LOAD_T, SIZE, BATCH = 15, (48, 64), 16


def original_clip(path: str, rng: np.random.Generator) -> np.ndarray:
    with open(path, "rb") as f:
        buf = f.read()
    hashlib.sha256(buf).hexdigest()
    with h5py.File(io.BytesIO(buf), "r") as h5:
        ncam = int(h5["env"].attrs["n_cams"])
        data = h5[f"env/cam{rng.integers(ncam)}_video/frames"][()].tobytes()
        states, actions = h5["env/state"][()], h5["policy/actions"][()]
    reader = imageio.get_reader(io.BytesIO(data), format="mp4")
    frames = np.stack([cv2.resize(im, (SIZE[1], SIZE[0]), interpolation=cv2.INTER_AREA) for im in reader])
    reader.close()
    start = rng.integers(0, len(frames) - LOAD_T + 1)
    return frames[start : start + LOAD_T], states[start : start + LOAD_T], actions[start : start + LOAD_T - 1]


def time_original(files: list[str], n: int) -> float:
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for i in range(n):
        original_clip(files[i % len(files)], rng)
    return n / (time.perf_counter() - start)


def time_loader(ds: RoboNetDataset, n: int, workers: int) -> float:
    sampler = RandomSampler(ds, replacement=True, num_samples=n)
    loader = DataLoader(ds, batch_size=BATCH, sampler=sampler, num_workers=workers,
                        persistent_workers=False, prefetch_factor=4 if workers else None)
    it = iter(loader)
    next(it)  # worker start-up is paid once per training run, not per clip
    start = time.perf_counter()
    count = 0
    for batch in it:
        count += batch["images"].shape[0]
    return count / (time.perf_counter() - start)


def simulated_collection(n: int) -> Path:
    """At least ``n`` trajectories from the simulated lab (six robots, one 96x128 camera), kept in /tmp."""
    from robonet.sim import collect_dataset

    robots = ("sawyer", "panda", "kuka", "baxter", "ur5e", "widowx")
    out = Path(tempfile.gettempdir()) / f"robonet-bench-sim-{n}"
    collect_dataset(out, robots=robots, n_per_robot=-(-n // len(robots)), seed=0, workers=2, cams=1,
                    image_size=(96, 128), steps=30, progress=True)  # resumes: files already there are kept
    return out


def run_dataset(name: str, root: Path, repeat: int, n_direct: int, n_cached: int) -> dict:
    cat = Catalog.build(root, progress=False)
    cache = FrameCache.build(cat, SIZE, progress=False)
    config = LoaderConfig(load_T=LOAD_T, img_size=SIZE)
    direct, cached = RoboNetDataset(cat, config), RoboNetDataset(cat, config, cache=cache)
    files = cat.files
    n_orig = max(30, n_direct // 4)
    results = {"trajectories": len(cat), "frame_dim": [int(v) for v in cat.frame["frame_dim"].iloc[0]]}
    runs = {"original": [], "direct_w0": [], "direct_w2": [], "cached_w0": [], "cached_w2": []}
    for _ in range(repeat):
        runs["original"].append(time_original(files, n_orig))
        runs["direct_w0"].append(time_loader(direct, n_direct, 0))
        runs["direct_w2"].append(time_loader(direct, n_direct, 2))
        runs["cached_w0"].append(time_loader(cached, n_cached, 0))
        runs["cached_w2"].append(time_loader(cached, n_cached, 2))
    for key, values in runs.items():
        results[f"{key}_clips_per_s"] = statistics.median(values)
        results[f"{key}_runs"] = values
    base = results["original_clips_per_s"]
    results["direct_speedup"] = max(results["direct_w0_clips_per_s"], results["direct_w2_clips_per_s"]) / base
    results["cached_speedup"] = max(results["cached_w0_clips_per_s"], results["cached_w2_clips_per_s"]) / base
    print(f"{name}: " + ", ".join(f"{k} {results[k + '_clips_per_s']:.1f}" for k in runs))
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-n", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        real = Path(tmp) / "real"
        shutil.copytree(SAMPLES, real)
        for path in real.iterdir():
            path.chmod(0o644)
        detail = {"real_samples": run_dataset("real", real, args.repeat, 320, 6400)}
    detail["simulated"] = run_dataset("simulated", simulated_collection(args.sim_n), args.repeat, 320, 6400)
    header = ["data", "trajectories", "frame size", "original", "direct w0", "direct w2", "cached w0",
              "cached w2", "direct / original", "cached / original"]
    rows = []
    for name, d in detail.items():
        rows.append([name, d["trajectories"], "x".join(map(str, d["frame_dim"]))] +
                    [d[f"{k}_clips_per_s"] for k in ("original", "direct_w0", "direct_w2", "cached_w0", "cached_w2")] +
                    [d["direct_speedup"], d["cached_speedup"]])
    table = markdown_table(header, rows)
    print(table)
    summary = {
        "direct_speedup_vs_original": statistics.median(d["direct_speedup"] for d in detail.values()),
        "cached_speedup_vs_original": statistics.median(d["cached_speedup"] for d in detail.values()),
        "real_direct_speedup_vs_original": detail["real_samples"]["direct_speedup"],
        "real_cached_speedup_vs_original": detail["real_samples"]["cached_speedup"],
        "sim_direct_speedup_vs_original": detail["simulated"]["direct_speedup"],
        "sim_cached_speedup_vs_original": detail["simulated"]["cached_speedup"],
    }
    modes = ["original", "direct_w0", "direct_w2", "cached_w0", "cached_w2"]
    bar_chart("loader", modes, {name: [d[f"{m}_clips_per_s"] for m in modes] for name, d in detail.items()},
              "clips/s (15 x 48x64, median)", log=True)
    notes = ("Clips/s are medians over runs; `w0`/`w2` = DataLoader workers. Speed-ups take the better "
             "worker setting. The simulated collection comes from `robonet.sim.collect_dataset` (six robots, "
             "one 96x128 camera, 31 frames).")
    write_results("loader", summary, detail, table, notes)


if __name__ == "__main__":
    main()
