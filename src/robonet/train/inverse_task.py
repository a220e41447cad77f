"""Training the inverse model: from clips of exploration to (context, current, goal) -> action.

A training sample is drawn from a clip at step ``t`` (after the context steps) with the goal
``k`` steps later, ``k`` uniform in 1..T-1-t. The target is the displacement of the
commanded pose from ``t`` to the goal, the sum of the actions in between. The next action
alone would be a poor target: under random exploration it is nearly independent of a goal
several steps away, so its regression shrinks towards zero and the controller crawls; the
displacement is a function of the two images, and the controller caps it to a step size
(a proportional controller that keeps moving straight at the goal).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from robonet.data.dataset import RoboNetDataset
from robonet.errors import ConfigError, RoboNetError
from robonet.models.configs import get_config
from robonet.models.inverse import InverseModel
from robonet.train import distributed
from robonet.train.config import TrainConfig
from robonet.train.tasks import Start, Task

_STAT_SAMPLES = 4096  # (t, k) draws for the target spread: enough for two significant digits
_VAL_SEED = 1234  # one fixed set of (t, k) for every validation
_VAL_DRAWS = 8  # (t, k) draws per validation clip: a small validation split still gives many targets


def draw_steps(batch_size: int, length: int, context: int, generator: torch.Generator | None = None
               ) -> tuple[Tensor, Tensor]:
    """``t`` (after ``context`` steps) and goal offsets ``k`` in 1..length-1-t, per sample."""
    t = torch.randint(context, length - 1, (batch_size,), generator=generator)
    k = 1 + (torch.rand(batch_size, generator=generator) * (length - 1 - t)).long()
    return t, k


def inverse_samples(batch: dict, device: torch.device, context: int, generator: torch.Generator | None = None
                    ) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
    """(context frames, context actions, current frame, goal frame, target displacement) of a
    batch of clips (first camera of each item, frames in [0, 1])."""
    images, actions = batch["images"][:, :, 0], batch["actions"].to(device).float()
    b, length = images.shape[:2]
    if length < context + 2:
        raise RoboNetError(f"clips of {length} frames are too short for {context} context steps and a goal")
    t, k = draw_steps(b, length, context, generator)
    rows = torch.arange(b)
    steps = t[:, None] - torch.arange(context, 0, -1)[None]  # the context steps before t
    frames = images[rows[:, None], steps].to(device).float().div_(255)
    current = images[rows, t].to(device).float().div_(255)
    goal = images[rows, t + k].to(device).float().div_(255)
    travelled = torch.cat([torch.zeros_like(actions[:, :1]), actions.cumsum(dim=1)], dim=1)
    target = travelled[rows, t + k] - travelled[rows, t]
    return frames, actions[rows[:, None], steps], current, goal, target


def statistics(dataset: RoboNetDataset, length: int, context: int) -> tuple[Tensor, Tensor]:
    """Per-dimension spreads (std) of the actions and of the displacement targets in ``dataset``."""
    runs = [torch.from_numpy(dataset.arrays(i)[0]).float() for i in range(len(dataset))]
    actions = torch.cat(runs)
    rng = np.random.default_rng(0)
    targets = []
    for _ in range(_STAT_SAMPLES):
        run = runs[int(rng.integers(len(runs)))]
        start = int(rng.integers(0, max(len(run) + 2 - length, 1)))
        clip = run[start : start + length - 1]
        t = int(rng.integers(context, len(clip)))
        k = int(rng.integers(1, len(clip) - t + 1))
        targets.append(clip[t : t + k].sum(dim=0))
    return actions.std(dim=0), torch.stack(targets).std(dim=0)


# Settings of the video task that this one has no use for: a run that changes one is refused
# rather than silently trained without it.
_VIDEO_ONLY = ("loss", "use_state", "state_weight", "tool_points", "schedule_k", "track_weight",
               "object_track_weight", "moved_track_weight", "gate_weight", "gate_lr")


class InverseTask(Task):
    """The one-step inverse model (docs/original.md), L1 on normalised displacements."""

    # At 1e-3, three of four runs on 200 sawyer trajectories (batch 32) never left the
    # zero-motion answer: validation L1 stayed at zero motion's for 4,000 steps. At 3e-4 the
    # same data and seed had left it by step 400 (docs/experiments.md).
    default_lr = 3e-4

    def __init__(self, cfg: TrainConfig):
        super().__init__(cfg)
        default = TrainConfig()
        changed = [name for name in _VIDEO_ONLY if getattr(cfg, name) != getattr(default, name)]
        if cfg.precision == "bf16":
            changed.append("precision (the inverse model trains in float32: under bf16 it does not learn)")
        if changed:
            raise ConfigError(f"the inverse model does not use {', '.join(changed)}: leave them at their defaults")

    def precision(self, device_type: str) -> str:
        return "precision fp32 (the inverse model always trains in float32)"

    def build(self, start: Start | None, train_set: RoboNetDataset) -> InverseModel:
        cfg = self.cfg
        if start:
            model = start.model
            if model.config.action_dim != cfg.target_adim:
                raise RoboNetError(f"{start.path}: model takes {model.config.action_dim}-D actions; "
                                   f"the run asks for {cfg.target_adim}")
            return model.train()
        model = InverseModel(get_config(cfg.model).replace(action_dim=cfg.target_adim, image_size=cfg.img_size))
        model.set_statistics(*statistics(train_set, cfg.load_T, model.config.context_frames))
        return model

    def _errors(self, net: nn.Module, model: InverseModel, batch: dict, device: torch.device,
                generator: torch.Generator | None = None) -> tuple[Tensor, Tensor]:
        """Normalised (prediction, target) of one draw of samples from the batch."""
        frames, actions, current, goal, target = inverse_samples(batch, device, model.config.context_frames,
                                                                 generator)
        # float32 always: under bf16 this model does not learn (see InverseModel.forward),
        # which is why the task refuses --precision bf16.
        predicted = net(frames, actions, current, goal)
        return predicted, target / model.target_scale

    def loss(self, net: nn.Module, batch: dict, device: torch.device, draw: int,
             schedule_step: float) -> tuple[Tensor, dict]:
        model = distributed.unwrap(net)
        generator = torch.Generator().manual_seed(self.cfg.seed * 1_000_003 + draw)
        predicted, target = self._errors(net, model, batch, device, generator)
        return (predicted - target).abs().mean(), {}

    @torch.no_grad()
    def validate(self, model: InverseModel, dataset: RoboNetDataset, device: torch.device,
                 batches: int) -> dict[str, float]:
        """Normalised L1 of the predicted displacement on ``_VAL_DRAWS`` fixed (t, goal) draws
        per validation clip, beside two trivial predictors on the same draws: the best
        constant (the per-dimension median of these targets, the L1-optimal constant, which
        no model can know in advance) and zero motion."""
        model.eval()
        loader = torch.utils.data.DataLoader(dataset, batch_size=self.cfg.batch_size, shuffle=False)
        generator = torch.Generator().manual_seed(_VAL_SEED)
        predictions, targets = [], []
        for i, batch in enumerate(loader):
            if i >= batches:
                break
            for _ in range(_VAL_DRAWS):
                predicted, target = self._errors(model, model, batch, device, generator)
                predictions.append(predicted)
                targets.append(target)
        model.train()
        predicted, target = torch.cat(predictions), torch.cat(targets)
        return {"l1": float((predicted - target).abs().mean()),
                "const_l1": float((target.median(dim=0).values - target).abs().mean()),
                "zero_l1": float(target.abs().mean()),
                "samples": float(len(target))}

    def describe(self, metrics: dict[str, float]) -> str:
        return (f"val action l1 {metrics['l1']:.4f} (best constant {metrics['const_l1']:.4f}, zero motion "
                f"{metrics['zero_l1']:.4f}; {int(metrics['samples'])} draws; units of the data's spread)")
