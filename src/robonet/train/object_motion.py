"""Training the object model (:class:`~robonet.models.object_motion.ObjectMotionModel`) on
object tracks under the commanded tool's path, and validating it against leaving the object
where it is.

The loss is the squared distance of each predicted position from the truth. Most steps leave
the object still, and a loss whose minimiser is a median (L1, or the plain distance the video
model's track loss uses) is minimised by predicting no motion whenever a push is uncertain:
trained with L1 on the same samples the model moved pushed objects 0.01 px where they went
7.2 px (docs/models.md, round 20). The squared distance's minimiser is the mean.

Each step is trained from where the object really was before it (teacher forcing), not from
the model's own answer for the step before: trained through its own rollout the model fitted
its training samples no better than the held-out ones, and planned worse (docs/models.md,
round 35). The planner still rolls it out on its own answers.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from robonet.data.object_samples import MotionSamples
from robonet.errors import ConfigError
from robonet.models.configs import ObjectMotionConfig
from robonet.models.loading import model_config
from robonet.models.object_motion import ObjectMotionModel
from robonet.progress import progress_bar
from robonet.train import checkpoint
from robonet.train.checkpoint import LAST
from robonet.train.divergence import finite_loss


@dataclass
class ObjectTrainConfig:
    """``steps`` of Adam on batches of ``batch_size``, the learning rate in one cycle to ``lr``
    and down, the gradient's norm clipped to ``grad_clip``; ``val_fraction`` of the starts held
    out; a checkpoint every ``save_every`` steps. ``teacher_forcing``: each step starts from the
    true track (False: from the model's own rollout, the recipe before round 35)."""

    steps: int = 4000
    batch_size: int = 256
    lr: float = 2e-3
    grad_clip: float = 50.0  # about 3x the median norm here (15-20): it trims the spikes, up to 140
    seed: int = 0
    val_fraction: float = 0.1
    save_every: int = 500
    teacher_forcing: bool = True

    def __post_init__(self) -> None:
        if (self.steps < 1 or self.batch_size < 1 or self.lr <= 0 or self.grad_clip <= 0
                or not 0 < self.val_fraction < 1):
            raise ConfigError("steps and batch_size must be positive, lr > 0, grad_clip > 0, and 0 < val_fraction < 1")

    def to_dict(self) -> dict:
        return asdict(self)


# What a run saved before a setting existed trained with.
_BEFORE = {"teacher_forcing": False}


def split(samples: MotionSamples, fraction: float, seed: int) -> tuple[MotionSamples, MotionSamples]:
    """(train, validation), by start: no scene is in both."""
    groups = np.unique(samples.group)
    held = np.random.default_rng(seed).permutation(groups)[:max(1, round(len(groups) * fraction))]
    val = np.isin(samples.group, held)
    return samples.subset(np.flatnonzero(~val)), samples.subset(np.flatnonzero(val))


@torch.no_grad()
def predict_tracks(model: ObjectMotionModel, start: Tensor, footprints: Tensor, glimpse: Tensor,
                   chunk: int = 4096) -> Tensor:
    """The model's (N, T, 2) tracks of samples' tensors (:meth:`MotionSamples.tensors`), in eval
    mode and in chunks, so that a whole collection fits in memory."""
    was_training = model.training
    model.eval()
    out = torch.cat([model(*b) for b in zip(start.split(chunk), footprints.split(chunk), glimpse.split(chunk),
                                             strict=True)])
    model.train(was_training)
    return out


def evaluate(model: ObjectMotionModel, samples: MotionSamples) -> dict[str, float]:
    """Final-step errors (pixels) on the samples that moved the object and on those that did
    not, beside what leaving the object where it is would be off by."""
    start, footprints, glimpse, track = samples.tensors()
    predicted = predict_tracks(model, start, footprints, glimpse)
    error = (predicted[:, -1] - track[:, -1]).norm(dim=-1)
    moved = (track[:, -1] - start).norm(dim=-1)
    pushed = torch.from_numpy(samples.moved())
    return {"samples": float(len(samples)), "pushed_share": float(pushed.float().mean()),
            "pushed_error_px": float(error[pushed].median()) if pushed.any() else float("nan"),
            "pushed_copy_px": float(moved[pushed].median()) if pushed.any() else float("nan"),
            "still_error_px": float(error[~pushed].mean()) if (~pushed).any() else float("nan")}


def train_object_model(samples: MotionSamples, out: str | Path, config: ObjectMotionConfig | None = None,
                       train: ObjectTrainConfig | None = None, stop_at: int | None = None,
                       init_from: str | Path | None = None,
                       progress: bool = True) -> tuple[ObjectMotionModel, dict[str, float]]:
    """Train on ``samples`` (a held-out share of starts validates) and save ``out``/last.pt, a
    checkpoint :func:`robonet.models.loading.load_model` reads; a run stopped midway (or at
    ``stop_at``) resumes from it where the uninterrupted run would be. With ``init_from`` (an
    object-model checkpoint of the same config) a new run starts from its weights: fine-tuning,
    with a fresh optimiser and schedule. Returns the model and its validation metrics."""
    config, train = config or ObjectMotionConfig(), train or ObjectTrainConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    train_set, val_set = split(samples, train.val_fraction, train.seed)
    if not len(train_set):
        raise ConfigError("every start was held out for validation: collect more starts")
    torch.manual_seed(train.seed)
    model = ObjectMotionModel(config)
    if init_from is not None and not (out / LAST).exists():
        start_state = checkpoint.load(init_from)
        if model_config(start_state, str(init_from)) != config:  # a field added since reads as its default
            raise ConfigError(f"{init_from}: an object model of other settings than this run's; "
                              "fine-tuning keeps the architecture")
        model.load_state_dict(start_state["model"])
    optimizer = torch.optim.Adam(model.parameters(), lr=train.lr)
    scheduler = torch.optim.lr_scheduler.OneCycleLR(optimizer, train.lr, total_steps=train.steps)
    generator = torch.Generator().manual_seed(train.seed)  # the batches: their stream resumes with the run
    step, seconds = 0, 0.0
    digest = samples.digest()  # which samples the run learns from, so that it resumes on the same
    if (out / LAST).exists():
        state = checkpoint.load(out / LAST)
        settings = {**_BEFORE, **state["train_config"]}
        if model_config(state, str(out / LAST)) != config or settings != train.to_dict():
            raise ConfigError(f"{out / LAST}: started with other settings; use a new output folder")
        if state["extra"].get("samples_digest", digest) != digest:  # runs saved before the digest resume
            raise ConfigError(f"{out / LAST}: started on other samples; use a new output folder")
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        generator.set_state(state["extra"]["batches_rng"])
        step, seconds = int(state["step"]), float(state["extra"]["seconds"])
    start, footprints, glimpse, track = train_set.tensors()

    def save() -> None:
        checkpoint.save(out / LAST, model, train, step, optimizer, scheduler,
                        extra={"seconds": seconds, "batches_rng": generator.get_state(), "samples_digest": digest})

    bar = progress_bar(total=train.steps, initial=step, desc="object model", unit="step", disable=not progress)
    began = time.perf_counter() - seconds
    end = train.steps if stop_at is None else min(stop_at, train.steps)
    while step < end:
        index = torch.randint(0, len(start), (train.batch_size,), generator=generator)
        truth = track[index]
        predicted = model(start[index], footprints[index], glimpse[index], truth if train.teacher_forcing else None)
        loss = (predicted - truth).square().sum(-1).mean()
        value = finite_loss(loss, step)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), train.grad_clip)
        optimizer.step()
        scheduler.step()
        step += 1
        bar.update(1)
        bar.set_postfix(loss=f"{value:.3f}")
        if step % train.save_every == 0 or step == end:
            seconds = time.perf_counter() - began
            save()
    bar.close()
    return model.eval(), evaluate(model, val_set) if len(val_set) else {}
