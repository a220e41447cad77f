"""Does a video model learn motion? Designated-pixel transport in a world whose motion is known.

PSNR over copy-last-frame rewards blur as much as motion (an L2-trained model had the best
PSNR and moved no pixel), so the figure to steer by is transport: put a one-hot map on the
synthetic end effector at the last context frame, roll the model out closed loop on the true
actions, and compare the map's centre of mass with the end effector's true image track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from robonet.models.precision import autocast
from robonet.models.predictor import VideoPredictor
from robonet.synthetic import SyntheticConfig, simulate
from robonet.train.metrics import psnr


def probe_world(height: int = 48, width: int = 64) -> SyntheticConfig:
    """The synthetic world rendered at the model's size, so no resize blurs the truth."""
    return SyntheticConfig(T=16, height=height, width=width)


@dataclass
class MotionProbe:
    """Held-out clips with the end effector's true track: ``frames`` (B, T, 3, H, W) in
    [0, 1], ``actions`` (B, T-1, 4), ``ee`` (B, T, 2) pixel (x, y), ``radius`` (B, T) px."""

    frames: Tensor
    actions: Tensor
    ee: Tensor
    radius: Tensor

    @classmethod
    def synthetic(cls, clips: int = 64, seed: int = 100_000, start: int = 3, length: int = 10,
                  world: SyntheticConfig | None = None) -> MotionProbe:
        """``clips`` episodes of seeds ``seed, seed+1, ...`` (far from any training seed),
        ``length`` frames each from ``start``."""
        world = world or probe_world()
        frames, actions, ee, radius = [], [], [], []
        window = slice(start, start + length)
        for s in range(seed, seed + clips):
            episode = simulate(s, config=world)
            frames.append(episode.trajectory.images[0][window])
            actions.append(episode.trajectory.actions[start:start + length - 1])
            ee.append(episode.ee_pixels[0, window])
            radius.append(episode.ee_radius[window])
        return cls(torch.from_numpy(np.stack(frames)).permute(0, 1, 4, 2, 3).float() / 255,
                   torch.from_numpy(np.stack(actions)).float(),
                   torch.from_numpy(np.stack(ee)).float(), torch.from_numpy(np.stack(radius)).float())


def measure_motion(model: VideoPredictor, probe: MotionProbe, precision: str = "fp32") -> dict[str, list[float]]:
    """Per predicted step (lists, step 1 first):

    - ``ee_true_px`` / ``ee_model_px``: how far the end effector really moved since the last
      context frame, and how far the model moved its designated pixel;
    - ``ee_gain``: projection of the model's displacement on the true one (1 follows, 0 copies);
    - ``ee_error_ratio``: mean |model - true| displacement over mean true displacement (1.0 is
      what copying scores);
    - ``psnr`` / ``copy_psnr``: of the predicted frames and of copy-last-frame;
    - ``flow_px`` / ``flow_px_on_ee``: mean magnitude of the previous frame's flow, everywhere
      and on the end effector's disk; ``prev_mask`` / ``prev_mask_on_ee``: the compositing
      weight of the warped previous frame, likewise; ``mask_entropy``: of the compositing
      weights over the sources (nats per pixel; 0 when one source takes all).
    """
    model.eval()
    n = model.config.context_frames
    b, t, _, h, w = probe.frames.shape
    p0 = probe.ee[:, n - 1].round().long()
    p0[:, 0].clamp_(0, w - 1)
    p0[:, 1].clamp_(0, h - 1)
    maps = torch.zeros(b, 1, h, w)
    maps[torch.arange(b), 0, p0[:, 1], p0[:, 0]] = 1
    seen = []
    transforms = model._transforms

    def recording(*args: object, **kwargs: object) -> object:
        out = transforms(*args, **kwargs)
        seen.append((out.grids[:, 0].detach().float(), out.masks.detach().float()))
        return out

    model._transforms = recording  # shadows the method on this instance only
    try:
        with autocast(precision):
            out = model.predict(probe.frames[:, :n], probe.actions[:, : n - 1], probe.actions[:, n - 1:],
                                pixel_maps=maps)
    finally:
        del model._transforms
    steps = out.frames.shape[1]
    ys, xs = torch.meshgrid(torch.arange(h).float(), torch.arange(w).float(), indexing="ij")
    m = out.maps[:, :, 0]
    mass = m.sum((-2, -1)).clamp_min(1e-8)
    centre = torch.stack([(m * xs).sum((-2, -1)) / mass, (m * ys).sum((-2, -1)) / mass], -1)
    moved = centre - p0[:, None].float()
    true = probe.ee[:, n:] - probe.ee[:, n - 1:n]
    target = probe.frames[:, n:]
    result: dict[str, list[float]] = {
        "ee_true_px": true.norm(dim=-1).mean(0).tolist(),
        "ee_model_px": moved.norm(dim=-1).mean(0).tolist(),
        "ee_gain": ((moved * true).sum((0, 2)) / (true**2).sum((0, 2)).clamp_min(1e-8)).tolist(),
        "ee_error_ratio": ((moved - true).norm(dim=-1).mean(0) / true.norm(dim=-1).mean(0).clamp_min(1e-8)).tolist(),
        "psnr": psnr(out.frames.clamp(0, 1), target).mean(0).tolist(),
        "copy_psnr": psnr(probe.frames[:, n - 1:n].expand_as(target), target).mean(0).tolist(),
    }
    flow, flow_ee, prev, prev_ee, entropy = [], [], [], [], []
    for k, (grid, masks) in enumerate(seen[-steps:]):
        mask = masks[:, 0]
        entropy.append(float(-(masks * masks.clamp_min(1e-12).log()).sum(1).mean()))
        fx = (grid[..., 0] + 1) * (w - 1) / 2 - xs
        fy = (grid[..., 1] + 1) * (h - 1) / 2 - ys
        magnitude = (fx**2 + fy**2).sqrt()
        c, r = probe.ee[:, n + k], probe.radius[:, n + k]
        disk = ((xs - c[:, 0, None, None]) ** 2 + (ys - c[:, 1, None, None]) ** 2 < r[:, None, None] ** 2).float()
        area = disk.sum().clamp_min(1)
        flow.append(magnitude.mean().item())
        flow_ee.append(((magnitude * disk).sum() / area).item())
        prev.append(mask.mean().item())
        prev_ee.append(((mask * disk).sum() / area).item())
    result.update(flow_px=flow, flow_px_on_ee=flow_ee, prev_mask=prev, prev_mask_on_ee=prev_ee, mask_entropy=entropy)
    return result
