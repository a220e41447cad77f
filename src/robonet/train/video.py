"""Training the video predictor: L1 (or L2) on the predicted frames with scheduled sampling,
validated closed loop against copy-last-frame, with prediction GIFs."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn
from torch.utils.data import DataLoader

from robonet.data.dataset import RoboNetDataset
from robonet.format.exceptions import RoboNetError
from robonet.media import grid_video
from robonet.models.configs import get_config
from robonet.models.losses import LOSSES, l1_loss
from robonet.models.precision import autocast
from robonet.models.predictor import VideoPredictor
from robonet.models.schedule import inverse_sigmoid
from robonet.train import checkpoint
from robonet.train.config import TrainConfig
from robonet.train.metrics import psnr
from robonet.train.tasks import Task


def clip_tensors(batch: dict, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(frames (B, T, C, H, W) in [0, 1], actions, states) of a batch's first camera."""
    frames = batch["images"][:, :, 0].to(device).float().div_(255)
    return frames, batch["actions"].to(device), batch["states"].to(device)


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


class VideoTask(Task):
    """The action-conditioned video predictor (DESIGN.md section 4)."""

    def build(self, init_from: str | None, train_set: RoboNetDataset) -> VideoPredictor:
        cfg = self.cfg
        if init_from:
            model, _ = checkpoint.load_model(init_from)
            mc = model.config
            if (mc.action_dim, mc.use_state) != (cfg.target_adim, cfg.use_state):
                raise RoboNetError(f"{init_from}: model takes {mc.action_dim}-D actions (use_state={mc.use_state}); "
                                   f"the run asks for {cfg.target_adim} (use_state={cfg.use_state})")
            return model.train()
        mc = get_config(cfg.model).replace(action_dim=cfg.target_adim, state_dim=cfg.target_sdim,
                                           use_state=cfg.use_state, image_size=cfg.img_size)
        return VideoPredictor(mc)

    def loss(self, net: nn.Module, batch: dict, device: torch.device, draw: int,
             schedule_step: float) -> tuple[Tensor, dict]:
        cfg = self.cfg
        frames, actions, states = clip_tensors(batch, device)
        prob = inverse_sigmoid(schedule_step, cfg.schedule_k)
        with autocast(cfg.precision):
            rollout = net(frames, actions, states if cfg.use_state else None, ground_truth_prob=prob)
        n = frames.shape[1] - rollout.frames.shape[1]
        return LOSSES[cfg.loss](rollout.frames.float(), frames[:, n:]), {"ground_truth_prob": prob}

    @torch.no_grad()
    def validate(self, model: VideoPredictor, dataset: RoboNetDataset, device: torch.device,
                 batches: int) -> dict[str, float]:
        """Closed-loop L1 and PSNR on fixed validation clips, beside copy-last-frame's."""
        cfg = self.cfg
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

    def describe(self, metrics: dict[str, float]) -> str:
        return (f"val l1 {metrics['l1']:.4f} (copy-last {metrics['copy_l1']:.4f}), "
                f"psnr {metrics['psnr']:.2f} dB (copy-last {metrics['copy_psnr']:.2f})")

    def visualise(self, model: VideoPredictor, dataset: RoboNetDataset, device: torch.device) -> np.ndarray:
        return prediction_grid(model, dataset, self.cfg, device)
