"""The training loop, shared by every model kind: the whole method, top to bottom.

Adam with the learning rate annealed linearly to zero, gradient clipping, bf16 autocast (where
the machine has native bf16) with channels_last, robots balanced by the sampler, validation,
checkpoints that resume, TensorBoard scalars (loss, learning rate, the gradient norm of each
part of the model every few steps, the task's GIFs), data-parallel training
under torchrun. What differs between the video predictor and the inverse model (building
the model, the loss of a batch, validation) is the :class:`~robonet.train.tasks.Task`
that ``cfg.model`` selects.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import torch
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader

from robonet.data.sampler import BalancedSampler
from robonet.errors import RoboNetError
from robonet.media import save_gif
from robonet.models.configs import get_config, kind_of_config
from robonet.models.loading import ENSEMBLE, HYBRID, from_state
from robonet.models.precision import to_channels_last
from robonet.progress import progress_bar
from robonet.train import checkpoint, distributed
from robonet.train.checkpoint import LAST
from robonet.train.config import TrainConfig
from robonet.train.datasets import datasets
from robonet.train.divergence import finite_loss
from robonet.train.inverse_task import InverseTask
from robonet.train.tasks import Start, Task
from robonet.train.video_task import VideoTask

GRAD_EVERY = 10  # steps between logged gradient norms


def gradient_norms(model: torch.nn.Module) -> dict[str, float]:
    """L2 norm of the gradient of each top-level part of ``model`` (its heads, encoder,
    decoder): the first thing to look at when one part stops learning."""
    norms = {}
    for name, child in model.named_children():
        grads = [p.grad.detach().float().norm() for p in child.parameters() if p.grad is not None]
        if grads:
            norms[name] = float(torch.stack(grads).norm())
    return norms


# What a resumed run may not change: the model, what it sees, and what it is trained to do.
RESUME_FIXED = ("model", "img_size", "load_T", "target_adim", "target_sdim", "use_state", "state_weight", "tool_points",
                "loss", "track_weight", "object_track_weight", "moved_track_weight", "batch_size", "data", "where")


# Model kind (``robonet.models.configs.kind_of_config``, a checkpoint's ``model_kind``) -> its task.
TASKS: dict[str, type[Task]] = {"video": VideoTask, "inverse": InverseTask}


def _trainable(kind: str) -> str:
    if kind == ENSEMBLE:
        raise RoboNetError("an ensemble's file holds several models: fine-tune from one model's checkpoint")
    if kind == HYBRID:
        raise RoboNetError("a hybrid's file holds a video model and object models, trained apart: fine-tune the "
                           "video model's checkpoint, then make the hybrid again (robonet model hybrid)")
    if kind not in TASKS:
        raise RoboNetError(f"the {kind} model does not train on a catalog selection: use `robonet {kind} train`")
    return kind


def task_for(cfg: TrainConfig, start: Start | None = None) -> Task:
    """The task of ``cfg.model``'s kind, or of the model being fine-tuned."""
    task = TASKS[_trainable(checkpoint.kind_of(start.model) if start else kind_of_config(get_config(cfg.model)))]
    return task(cfg if cfg.lr is not None else dataclasses.replace(cfg, lr=task.default_lr))


def config_changes(cfg: TrainConfig, saved: dict) -> list[str]:
    """``"name=saved (now new)"`` for each :data:`RESUME_FIXED` setting ``cfg`` changes from a
    checkpoint's ``train_config`` (settings the checkpoint predates are not compared)."""
    before = TrainConfig.from_dict(saved).to_dict() if saved else {}
    now = cfg.to_dict()
    return [f"{k}={before[k]!r} (now {now[k]!r})" for k in RESUME_FIXED if k in saved and before[k] != now[k]]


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
    # Before the data is read: a model this loop cannot train fails at once.
    start_state = checkpoint.load(init_from) if init_from else None
    _trainable(kind_of_config(get_config(cfg.model)) if start_state is None else checkpoint.kind(start_state))
    world = distributed.init()
    torch.manual_seed(cfg.seed + world.rank)
    out = Path(cfg.out)
    with distributed.main_first(world):
        sets = datasets(cfg, progress=world.main)
    train_set, val_set = sets["train"], sets["val"]
    start = Start(str(init_from), from_state(start_state, str(init_from))) if start_state is not None else None
    task = task_for(cfg, start)
    cfg = task.cfg  # with the kind's learning rate where the run names none
    model = task.build(start, train_set).to(world.device)
    if cfg.channels_last:
        to_channels_last(model)
    if world.main:
        print(f"{cfg.model}: {task.precision(world.device.type)}, lr {cfg.lr:g}"
              + ("" if cfg.gate_lr is None else f" (contact gate {cfg.gate_lr:g})"))
    optimizer = torch.optim.Adam(task.param_groups(model), lr=cfg.lr)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: max(0.0, 1.0 - s / cfg.steps))
    start, spent = 0, 0.0
    if resume and (out / LAST).exists():
        state = checkpoint.load(out / LAST)
        changed = config_changes(cfg, state.get("train_config", {}))
        if changed:
            raise RoboNetError(f"{out / LAST}: the run was started with {', '.join(changed)}; resuming it "
                               "with other settings would mix two runs (use a new --out)")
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
    writer = None
    if world.main:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(out / "tensorboard"))
    sampler = BalancedSampler(train_set, by=cfg.balance_by, num_samples=cfg.steps * cfg.batch_size,
                              seed=cfg.seed, rank=world.rank, world_size=world.size, keyed=True,
                              start=start * cfg.batch_size)
    loader = DataLoader(train_set, batch_size=cfg.batch_size, sampler=sampler, num_workers=cfg.num_workers,
                        drop_last=True, persistent_workers=False)
    # A budgeted run has no known step count: its bar counts steps without a total.
    bar = progress_bar(total=cfg.steps if budget is None else None, initial=start, desc="train", unit="step",
               disable=not world.main)
    step, began = start, time.time() - spent
    for batch in loader:
        schedule_step = step if budget is None else _budget_step(time.time() - began, budget, cfg.schedule_k)
        loss, scalars = task.loss(net, batch, world.device, step * world.size + world.rank, schedule_step)
        loss_item = finite_loss(loss, step)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if writer is not None and step % GRAD_EVERY == 0:
            for name, norm in gradient_norms(model).items():
                writer.add_scalar(f"grad/{name}", norm, step)
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        optimizer.step()
        step += 1
        seconds = distributed.mean(time.time() - began, world)  # one clock for every rank
        if budget is None:
            scheduler.step()
        else:
            for group in optimizer.param_groups:  # each from its own peak (LambdaLR's initial_lr)
                group["lr"] = group["initial_lr"] * max(0.0, 1.0 - seconds / budget)
        loss_value = distributed.mean(loss_item, world)
        bar.update()
        # A budgeted bar has no total, hence no ETA of its own: the budget's remainder is one.
        left = {} if budget is None else {"left": f"{max(0.0, budget - seconds) / 60:.1f}min"}
        bar.set_postfix(loss=f"{loss_value:.4f}", **{k: f"{v:.2f}" for k, v in scalars.items()}, **left)
        if writer is not None:
            writer.add_scalar("train/loss", loss_value, step)
            writer.add_scalar("train/lr", optimizer.param_groups[0]["lr"], step)
            for key, value in scalars.items():
                writer.add_scalar(f"train/{key}", value, step)
        last = step == cfg.steps or step == stop_at or (budget is not None and seconds >= budget)
        if world.main and (step % cfg.val_every == 0 or last):
            metrics = task.validate(model, val_set, world.device, cfg.val_batches)
            for key, value in metrics.items():
                writer.add_scalar(f"val/{key}", value, step)
            bar.write(f"step {step}: {task.describe(metrics)}")
        if world.main and (step % cfg.gif_every == 0 or last):
            grid = task.visualise(model, val_set, world.device)
            if grid is not None:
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
