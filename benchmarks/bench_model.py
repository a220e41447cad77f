"""Video predictor speed on this machine: planning throughput and training step time.

For each config: predict() of 600 action sequences x 15 steps (the planner's load, with a
designated-pixel map) in fp32, bf16 autocast + channels_last, and that plus a compiled step;
one training step (batch 16, 15-frame clips, L1, Adam) in fp32 and bf16 + channels_last,
with its floating-point operations counted by FlopCounterMode. The machine's matmul and conv
peaks are measured in the same run. Writes benchmarks/results/model.json.

    .venv/bin/python benchmarks/bench_model.py            # about 4 minutes on 2 cores
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from robonet.models import (
    autocast,
    build,
    count_params,
    inverse_sigmoid,
    l1_loss,
    macs_per_frame,
    to_channels_last,
)

RESULTS = Path(__file__).resolve().parent / "results" / "model.json"
H, W = 48, 64
SEQUENCES, HORIZON = 600, 15
TRAIN_BATCH, TRAIN_T = 16, 15


def _timed(fn: Callable[[], object], repeats: int) -> float:
    """Median seconds of ``repeats`` calls after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def measure_peaks() -> dict[str, float]:
    """GFLOP/s of a 2048^2 matmul and of the reference conv of docs/original.md, fp32 and bf16."""
    a, b = torch.randn(2048, 2048), torch.randn(2048, 2048)
    conv = to_channels_last(torch.nn.Conv2d(64, 128, 3, padding=1))
    x = torch.randn(200, 64, 24, 32).contiguous(memory_format=torch.channels_last)
    mm_flops, conv_flops = 2 * 2048**3, 2 * 200 * 24 * 32 * 64 * 128 * 9
    peaks = {}
    with torch.no_grad():
        for precision in ("fp32", "bf16"):
            with autocast(precision):
                peaks[f"matmul_{precision}"] = mm_flops / _timed(lambda: a @ b, 3) / 1e9
                peaks[f"conv_{precision}"] = conv_flops / _timed(lambda: conv(x), 3) / 1e9
    return peaks


def bench_predict(name: str, variant: str) -> dict[str, float]:
    """predict() of SEQUENCES x HORIZON frames; ``variant`` is fp32, bf16 or bf16+compile."""
    torch.manual_seed(0)
    model = build(name).eval()
    if variant != "fp32":
        to_channels_last(model)
    if variant == "bf16+compile":
        model.compile_step()
    precision = "fp32" if variant == "fp32" else "bf16"
    context = torch.rand(1, 2, 3, H, W)
    context_actions = torch.rand(1, 1, 4) - 0.5
    future = torch.rand(SEQUENCES, HORIZON, 4) - 0.5
    maps = torch.zeros(1, 1, H, W)
    maps[0, 0, H // 2, W // 2] = 1.0
    with autocast(precision):
        start = time.perf_counter()
        model.predict(context, context_actions, future[:, :2], pixel_maps=maps)
        first = time.perf_counter() - start
        start = time.perf_counter()
        model.predict(context, context_actions, future, pixel_maps=maps)
        seconds = time.perf_counter() - start
    return {
        "seconds": seconds,
        "frames_per_s": SEQUENCES * HORIZON / seconds,
        "first_call_s": first,
    }


def bench_train(name: str, precision: str, repeats: int) -> dict[str, float]:
    """One optimiser step on a (TRAIN_BATCH, TRAIN_T) clip batch, with scheduled sampling."""
    torch.manual_seed(0)
    model = build(name).train()
    if precision == "bf16":
        to_channels_last(model)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    frames = torch.rand(TRAIN_BATCH, TRAIN_T, 3, H, W)
    actions = torch.rand(TRAIN_BATCH, TRAIN_T - 1, 4) - 0.5
    prob = inverse_sigmoid(3000)

    def step() -> None:
        with autocast(precision):
            out = model(frames, actions, ground_truth_prob=prob)
        loss = l1_loss(out.frames, frames[:, 2:])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    with FlopCounterMode(display=False) as counter:
        step()
    seconds = _timed(step, repeats)
    flops = counter.get_total_flops()
    return {
        "seconds_per_step": seconds,
        "samples_per_s": TRAIN_BATCH / seconds,
        "gflop_per_step": flops / 1e9,
        "achieved_gflop_s": flops / seconds / 1e9,
    }


def machine() -> dict[str, object]:
    cpu = platform.processor() or "unknown"
    flags: set[str] = set()
    if Path("/proc/cpuinfo").exists():
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
            elif line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "threads": torch.get_num_threads(),
        "avx512_bf16": "avx512_bf16" in flags,
        "amx_bf16": "amx_bf16" in flags,
        "torch": torch.__version__,
        "python": platform.python_version(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", default=["tiny", "base"])
    parser.add_argument("--threads", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--no-compile", action="store_true", help="skip the compiled variant")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    load_before = os.getloadavg()
    peaks = measure_peaks()
    print("peaks GFLOP/s: " + ", ".join(f"{k} {v:.0f}" for k, v in peaks.items()), flush=True)
    variants = ["fp32", "bf16"] + ([] if args.no_compile else ["bf16+compile"])
    configs = {}
    for name in args.configs:
        model = build(name)
        entry: dict[str, object] = {
            "params": count_params(model),
            "macs_per_frame": macs_per_frame(model),
            "predict": {},
            "train": {},
        }
        for variant in variants:
            entry["predict"][variant] = bench_predict(name, variant)
            print(f"{name} predict {variant}: {entry['predict'][variant]}", flush=True)
        for precision in ("fp32", "bf16"):
            entry["train"][precision] = bench_train(name, precision, repeats=3)
            print(f"{name} train {precision}: {entry['train'][precision]}", flush=True)
        configs[name] = entry

    print(f"\n{'config':6} {'params':>9} {'MMAC/frame':>10} | predict {SEQUENCES}x{HORIZON} frames/s"
          f" {'':>12} | train step s (batch {TRAIN_BATCH}x{TRAIN_T})")
    print(f"{'':6} {'':>9} {'':>10} | {'fp32':>8} {'bf16':>8} {'bf16+cmp':>9} {'first':>7} |"
          f" {'fp32':>6} {'bf16':>6} {'GFLOP/s bf16':>12}")
    for name, e in configs.items():
        p, t = e["predict"], e["train"]
        cmp = p.get("bf16+compile")
        print(f"{name:6} {e['params']:>9,} {e['macs_per_frame'] / 1e6:>10.1f} |"
              f" {p['fp32']['frames_per_s']:>8.0f} {p['bf16']['frames_per_s']:>8.0f}"
              f" {cmp['frames_per_s'] if cmp else float('nan'):>9.0f}"
              f" {cmp['first_call_s'] if cmp else float('nan'):>6.0f}s |"
              f" {t['fp32']['seconds_per_step']:>6.2f} {t['bf16']['seconds_per_step']:>6.2f}"
              f" {t['bf16']['achieved_gflop_s']:>12.0f}")

    summary: dict[str, float] = {f"peak_{k}_gflop_s": round(v, 1) for k, v in peaks.items()}
    if "base" in configs:
        base = configs["base"]
        train_speedup = (
            base["train"]["fp32"]["seconds_per_step"] / base["train"]["bf16"]["seconds_per_step"]
        )
        summary.update(
            bf16_speedup_vs_fp32=round(train_speedup, 2),
            bf16_speedup_train=round(train_speedup, 2),
            bf16_speedup_predict=round(
                base["predict"]["bf16"]["frames_per_s"] / base["predict"]["fp32"]["frames_per_s"],
                2,
            ),
            predict_frames_per_s_base=round(
                max(v["frames_per_s"] for v in base["predict"].values()), 1
            ),
            predict_frames_per_s_base_fp32=round(base["predict"]["fp32"]["frames_per_s"], 1),
            train_samples_per_s_base_fp32=round(base["train"]["fp32"]["samples_per_s"], 2),
            train_samples_per_s_base_bf16=round(base["train"]["bf16"]["samples_per_s"], 2),
            train_gflop_s_base_bf16=round(base["train"]["bf16"]["achieved_gflop_s"], 1),
            macs_per_frame_base=base["macs_per_frame"],
            params_base=base["params"],
        )
        if "bf16+compile" in base["predict"]:
            summary["compile_speedup_predict"] = round(
                base["predict"]["bf16+compile"]["frames_per_s"]
                / base["predict"]["bf16"]["frames_per_s"], 2,
            )
    result = {
        "summary": summary,
        "command": " ".join([os.path.relpath(sys.executable), *sys.argv]),
        "machine": machine(),
        # Other work on these shared cores slows every figure; the 1-minute load says how much.
        "load_average_1min": {"before": load_before[0], "after": os.getloadavg()[0]},
        "load": {"sequences": SEQUENCES, "horizon": HORIZON, "train_batch": TRAIN_BATCH,
                 "train_clip": TRAIN_T, "image": [H, W]},
        "configs": configs,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
