"""The video-prediction training loop: the whole method, top to bottom.

L1 (or L2) loss on the predicted frames, scheduled sampling with an inverse-sigmoid
schedule, Adam with the learning rate annealed linearly to zero, gradient clipping, bf16
autocast with channels_last on the CPU, robots balanced by the sampler, periodic
validation (closed loop, against copy-last-frame), checkpoints that resume, TensorBoard
scalars and prediction GIFs, and data-parallel training under torchrun.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import torch
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader
from tqdm.auto import tqdm

from robonet.data.dataset import RoboNetDataset
from robonet.data.sampler import BalancedSampler
from robonet.format.exceptions import RoboNetError
from robonet.media import grid_video, save_gif
from robonet.models.configs import get_config
from robonet.models.losses import l1_loss, l2_loss
from robonet.models.precision import autocast, to_channels_last
from robonet.models.predictor import VideoPredictor
from robonet.models.schedule import inverse_sigmoid
from robonet.train import checkpoint, distributed
from robonet.train.config import TrainConfig
from robonet.train.data import datasets
from robonet.train.metrics import psnr

LAST = "last.pt"


def clip_tensors(batch: dict, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(frames (B, T, C, H, W) in [0, 1], actions, states) of a batch's first camera."""
    frames = batch["images"][:, :, 0].to(device).float().div_(255)
    return frames, batch["actions"].to(device), batch["states"].to(device)


def _build_model(cfg: TrainConfig, init_from: str | None) -> VideoPredictor:
    if init_from:
        model, state = checkpoint.load_model(init_from)
        mc = model.config
        if (mc.action_dim, mc.use_state) != (cfg.target_adim, cfg.use_state):
            raise RoboNetError(f"{init_from}: model takes {mc.action_dim}-D actions (use_state={mc.use_state}); "
                               f"the run asks for {cfg.target_adim} (use_state={cfg.use_state})")
        return model.train()
    mc = get_config(cfg.model).replace(action_dim=cfg.target_adim, state_dim=cfg.target_sdim,
                                       use_state=cfg.use_state, image_size=cfg.img_size)
    return VideoPredictor(mc)


@torch.no_grad()
def validate(model: VideoPredictor, dataset: RoboNetDataset, cfg: TrainConfig, device: torch.device,
             batches: int) -> dict[str, float]:
    """Closed-loop L1 and PSNR on fixed validation clips, beside copy-last-frame's."""
    model.eval()
    loader = DataLoader(dataset, batch_size=cfg.batch_size, shuffle=False)
    n = model.config.context_frames
    totals = {"l1": 0.0, "psnr": 0.0, "copy_l1": 0.0, "copy_psnr": 0.0}
    count = 0
    for i, batch in enumerate(loader):
        if i >= batches:
            break
        frames, actions, states = clip_tensors(batch, device)
        with autocast(cfg.precision):
            out = model(frames, actions, states if cfg.use_state else None, ground_truth_prob=0.0)
        target = frames[:, n:]
        copy = frames[:, n - 1 : n].expand_as(target)
        predicted = out.frames.float().clamp(0, 1)
        b = frames.shape[0]
        totals["l1"] += float(l1_loss(predicted, target)) * b
        totals["psnr"] += float(psnr(predicted, target).mean()) * b
        totals["copy_l1"] += float(l1_loss(copy, target)) * b
        totals["copy_psnr"] += float(psnr(copy, target).mean()) * b
        count += b
    model.train()
    return {k: v / max(count, 1) for k, v in totals.items()}


@torch.no_grad()
def prediction_grid(model: VideoPredictor, dataset: RoboNetDataset, cfg: TrainConfig, device: torch.device,
                    samples: int = 4) -> np.ndarray:
    """(T, H', W', 3) uint8: one row per clip, ground truth beside the closed-loop prediction."""
    model.eval()
    items = [dataset[i] for i in range(min(samples, len(dataset)))]
    batch = {k: torch.stack([it[k] for it in items]) for k in ("images", "actions", "states")}
    frames, actions, states = clip_tensors(batch, device)
    with autocast(cfg.precision):
        out = model(frames, actions, states if cfg.use_state else None, ground_truth_prob=0.0)
    n = model.config.context_frames
    predicted = torch.cat([frames[:, :n], out.frames.float().clamp(0, 1)], dim=1)
    model.train()

    def to_uint8(x: torch.Tensor) -> np.ndarray:
        return (x.permute(0, 2, 3, 1).cpu().numpy() * 255).round().astype(np.uint8)

    return grid_video([[to_uint8(frames[i]), to_uint8(predicted[i])] for i in range(len(items))])


def _budget_step(seconds: float, budget: float, k: float) -> float:
    """The schedule step at which a budgeted run stands: the inverse sigmoid's drop (at
    ``k ln k``) falls at 40% of the budget, whatever the machine's speed."""
    return seconds / budget * k * math.log(k) / 0.4


def train(cfg: TrainConfig, init_from: str | None = None, resume: bool = True,
          stop_at: int | None = None) -> Path:
    """Train (or fine-tune from ``init_from``) and return the path of the last checkpoint.

    With ``resume`` and a ``last.pt`` in ``cfg.out``, the run continues from it: model,
    optimiser, learning-rate schedule, random state and position in the data stream, so the
    result is the one an uninterrupted run gives (for step-scheduled runs; a budgeted run
    depends on the machine's speed). ``stop_at`` ends the run early at that step with a
    checkpoint, as an interruption would.
    """
    world = distributed.init()
    torch.manual_seed(cfg.seed + world.rank)
    out = Path(cfg.out)
    sets = datasets(cfg, progress=world.main)
    train_set, val_set = sets["train"], sets["val"]
    model = _build_model(cfg, init_from).to(world.device)
    if cfg.channels_last:
        to_channels_last(model)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: max(0.0, 1.0 - s / cfg.steps))
    start, spent = 0, 0.0
    if resume and (out / LAST).exists():
        state = checkpoint.load(out / LAST)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        start = int(state["step"])
        torch.set_rng_state(state["extra"]["torch_rng"][world.rank])
        spent = float(state["extra"].get("seconds", 0.0))
        if world.main:
            print(f"resuming {out / LAST} at step {start}")
    budget = None if cfg.budget_minutes is None else cfg.budget_minutes * 60
    if start >= cfg.steps or (budget is not None and spent >= budget):
        distributed.shutdown(world)
        return out / LAST
    net = DistributedDataParallel(model) if world.size > 1 else model
    loss_fn = l1_loss if cfg.loss == "l1" else l2_loss
    writer = None
    if world.main:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(out / "tensorboard"))
    sampler = BalancedSampler(train_set, by=cfg.balance_by, num_samples=cfg.steps * cfg.batch_size,
                              seed=cfg.seed, rank=world.rank, world_size=world.size, keyed=True,
                              start=start * cfg.batch_size)
    loader = DataLoader(train_set, batch_size=cfg.batch_size, sampler=sampler, num_workers=cfg.num_workers,
                        drop_last=True, persistent_workers=False)
    n = model.config.context_frames
    # A budgeted run has no known step count: its bar counts steps without a total.
    bar = tqdm(total=cfg.steps if budget is None else None, initial=start, desc="train", unit="step",
               disable=not world.main)
    step, began = start, time.time() - spent
    for batch in loader:
        frames, actions, states = clip_tensors(batch, world.device)
        prob = inverse_sigmoid(step if budget is None else _budget_step(time.time() - began, budget, cfg.schedule_k),
                               cfg.schedule_k)
        with autocast(cfg.precision):
            rollout = net(frames, actions, states if cfg.use_state else None, ground_truth_prob=prob)
        loss = loss_fn(rollout.frames.float(), frames[:, n:])
        loss_item = loss.item()
        if not math.isfinite(loss_item):
            raise RoboNetError(f"training diverged at step {step}: loss {loss_item}")
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        optimizer.step()
        step += 1
        seconds = distributed.mean(time.time() - began, world)  # one clock for every rank
        if budget is None:
            scheduler.step()
        else:
            for group in optimizer.param_groups:
                group["lr"] = cfg.lr * max(0.0, 1.0 - seconds / budget)
        loss_value = distributed.mean(loss_item, world)
        bar.update()
        bar.set_postfix(loss=f"{loss_value:.4f}", gt=f"{prob:.2f}")
        if writer is not None:
            writer.add_scalar("train/loss", loss_value, step)
            writer.add_scalar("train/lr", optimizer.param_groups[0]["lr"], step)
            writer.add_scalar("train/ground_truth_prob", prob, step)
        last = step == cfg.steps or step == stop_at or (budget is not None and seconds >= budget)
        if world.main and (step % cfg.val_every == 0 or last):
            metrics = validate(model, val_set, cfg, world.device, cfg.val_batches)
            for key, value in metrics.items():
                writer.add_scalar(f"val/{key}", value, step)
            bar.write(f"step {step}: val l1 {metrics['l1']:.4f} (copy-last {metrics['copy_l1']:.4f}), "
                      f"psnr {metrics['psnr']:.2f} dB (copy-last {metrics['copy_psnr']:.2f})")
        if world.main and (step % cfg.gif_every == 0 or last):
            grid = prediction_grid(model, val_set, cfg, world.device)
            save_gif(grid, out / f"predictions_step{step:06d}.gif")
            writer.add_image("val/prediction_last_frame", grid[-1], step, dataformats="HWC")
        if step % cfg.checkpoint_every == 0 or last:
            rng_states = distributed.gather_rng(world)
            if world.main:
                checkpoint.save(out / LAST, model, cfg, step, optimizer, scheduler,
                                {"torch_rng": rng_states, "seconds": seconds})
        if last:
            break
    bar.close()
    if world.size > 1:
        spread = distributed.parameter_spread(model, world)
        if world.main:
            print(f"parameters across {world.size} processes differ by at most {spread:.3g}")
    if writer is not None:
        writer.close()
    distributed.shutdown(world)
    return out / LAST
