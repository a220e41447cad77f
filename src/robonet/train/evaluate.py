"""Evaluate a video model on a split: PSNR and SSIM per predicted step, beside copy-last-frame."""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from robonet.errors import RoboNetError
from robonet.media import save_gif
from robonet.models.precision import autocast
from robonet.progress import progress_bar
from robonet.train import checkpoint
from robonet.train.config import TrainConfig
from robonet.train.datasets import datasets
from robonet.train.metrics import psnr, ssim
from robonet.train.video_task import clip_tensors, conditioning, prediction_grid


@torch.no_grad()
def evaluate(ckpt: str | os.PathLike, data: str | None = None, split: str = "test", where: str | None = None,
             out: str | os.PathLike | None = None, max_batches: int | None = None,
             batch_size: int = 16) -> dict:
    """Closed-loop predictions on ``split`` of the checkpoint's data (or ``data``).

    Writes ``eval_<split>.json`` (per-step means) and ``eval_<split>.gif`` (ground truth
    beside prediction) into ``out`` (default: the checkpoint's folder) and returns the JSON.
    LPIPS is not reported: its backbone weights cannot be fetched here.
    """
    model, state = checkpoint.load_model(ckpt)
    if checkpoint.kind(state) != "video":
        raise RoboNetError(f"{ckpt}: {'an' if checkpoint.kind(state)[0] in 'aeiou' else 'a'} "
                           f"{checkpoint.kind(state)} model; evaluate scores video models (robonet bench reach runs "
                           "inverse models)")
    cfg = TrainConfig.from_dict(state["train_config"])
    if data is not None:
        cfg.data = data
    if where is not None:
        cfg.where = where
    cfg.cache = False
    dataset = datasets(cfg, names=(split,), fallback=False)[split]
    n = model.config.context_frames
    sums: dict[str, torch.Tensor] = {}
    count = 0
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=False)
    for i, batch in enumerate(progress_bar(loader, desc=f"evaluate {split}", unit="batch")):
        if max_batches is not None and i >= max_batches:
            break
        frames, actions, states = clip_tensors(batch, torch.device("cpu"))
        with autocast(cfg.precision):
            rollout = model(frames, actions, **conditioning(batch, cfg, states), ground_truth_prob=0.0)
        target = frames[:, n:]
        predicted = rollout.frames.float().clamp(0, 1)
        copy = frames[:, n - 1 : n].expand_as(target)
        for name, value in (("psnr", psnr(predicted, target)), ("ssim", ssim(predicted, target)),
                            ("copy_last_psnr", psnr(copy, target)), ("copy_last_ssim", ssim(copy, target))):
            sums[name] = sums.get(name, 0) + value.sum(dim=0)
        count += frames.shape[0]
    per_step = {k: (v / count).tolist() for k, v in sums.items()}
    result = {
        "checkpoint": str(ckpt),
        "split": split,
        "clips": count,
        "predicted_steps": len(per_step["psnr"]),
        "mean": {k: sum(v) / len(v) for k, v in per_step.items()},
        "per_step": per_step,
        "lpips": "not computed: no LPIPS backbone weights are available offline",
    }
    out = Path(out) if out is not None else Path(ckpt).parent
    out.mkdir(parents=True, exist_ok=True)
    (out / f"eval_{split}.json").write_text(json.dumps(result, indent=2) + "\n")
    save_gif(prediction_grid(model, dataset, cfg, torch.device("cpu")), out / f"eval_{split}.gif")
    return result


def format_table(result: dict) -> str:
    steps = result["per_step"]
    lines = ["step  PSNR model  PSNR copy-last  SSIM model  SSIM copy-last"]
    for t in range(result["predicted_steps"]):
        lines.append(f"{t + 1:>4}  {steps['psnr'][t]:>10.2f}  {steps['copy_last_psnr'][t]:>14.2f}  "
                     f"{steps['ssim'][t]:>10.3f}  {steps['copy_last_ssim'][t]:>14.3f}")
    m = result["mean"]
    lines.append(f"mean  {m['psnr']:>10.2f}  {m['copy_last_psnr']:>14.2f}  {m['ssim']:>10.3f}  "
                 f"{m['copy_last_ssim']:>14.3f}")
    return "\n".join(lines)
