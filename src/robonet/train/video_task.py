"""Training the video predictor: L1 (or L2, or pyramid L1) on the predicted frames with
scheduled sampling, plus, where the data carries pixel tracks, the distance its designated
pixels end from the truth and, with a contact gate, whether it says each point moved; validated
closed loop against copy-last-frame, with prediction GIFs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn
from torch.utils.data import DataLoader

from robonet.data.dataset import RoboNetDataset
from robonet.errors import RoboNetError
from robonet.media import grid_video
from robonet.models.configs import get_config
from robonet.models.loading import with_map_heads, with_state, with_tool_points
from robonet.models.losses import LOSSES, gate_loss, l1_loss, track_loss
from robonet.models.pixel_maps import expected_pixels, point_maps
from robonet.models.precision import autocast
from robonet.models.predictor import VideoPredictor
from robonet.models.schedule import inverse_sigmoid
from robonet.train import distributed
from robonet.train.config import GATE_MOVED_PX, TrainConfig
from robonet.train.metrics import psnr
from robonet.train.tasks import Start, Task


def clip_tensors(batch: dict, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(frames (B, T, C, H, W) in [0, 1], actions, states) of a batch's first camera."""
    frames = batch["images"][:, :, 0].to(device).float().div_(255)
    return frames, batch["actions"].to(device), batch["states"].to(device)


def conditioning(batch: dict, cfg: TrainConfig, states: Tensor) -> dict[str, Tensor | None]:
    """The model's inputs beside frames and actions: the states, and the first camera's
    commanded tool footprints, where the run uses them."""
    given: dict[str, Tensor | None] = {"states": states if cfg.use_state else None}
    if cfg.tool_points:
        given["tool_points"] = batch["tool_points"][:, :, 0].to(states.device)
    return given


@torch.no_grad()
def prediction_grid(model: VideoPredictor, dataset: RoboNetDataset, cfg: TrainConfig, device: torch.device,
                    samples: int = 4) -> np.ndarray:
    """(T, H', W', 3) uint8: one row per clip, ground truth beside the closed-loop prediction."""
    model.eval()
    items = [dataset[i] for i in range(min(samples, len(dataset)))]
    batch = {k: torch.stack([it[k] for it in items]) for k in ("images", "actions", "states", "tool_points")
             if k in items[0]}
    frames, actions, states = clip_tensors(batch, device)
    with autocast(cfg.precision):
        out = model(frames, actions, **conditioning(batch, cfg, states), ground_truth_prob=0.0)
    n = model.config.context_frames
    predicted = torch.cat([frames[:, :n], out.frames.float().clamp(0, 1)], dim=1)
    model.train()

    def to_uint8(x: torch.Tensor) -> np.ndarray:
        return (x.permute(0, 2, 3, 1).cpu().numpy() * 255).round().astype(np.uint8)

    return grid_video([[to_uint8(frames[i]), to_uint8(predicted[i])] for i in range(len(items))])


@dataclass
class Tracked:
    """A batch's pixel tracks (first camera) around the end of its context: ``start`` (B, M, 2)
    at the last context frame, ``future`` (B, T, M, 2) at the predicted frames, and ``valid``
    (B, T, M), true where a point is in view both at the start and then."""

    start: Tensor
    future: Tensor
    valid: Tensor

    def start_maps(self, size: tuple[int, int]) -> Tensor:
        return point_maps(self.start, tuple(size))

    def weights(self, cfg: TrainConfig) -> Tensor:
        """(B, 1, M) weights of the points in the track loss: 1 for the tool, the config's
        object weight for each object, times ``moved_track_weight`` where it moved over 1 px."""
        moved = ((self.future - self.start[:, None]).norm(dim=-1) * self.valid).amax(dim=1) > 1.0
        weights = torch.where(moved, cfg.object_track_weight * cfg.moved_track_weight, cfg.object_track_weight)
        weights[:, 0] = 1.0  # robonet.data.tracks: the tool first, then the objects
        return weights[:, None]

    def step_moved(self) -> tuple[Tensor, Tensor]:
        """(moved, valid), both (B, T, M): whether each point moved more than
        ``GATE_MOVED_PX`` in each predicted step, and whether it was tracked at both ends of it."""
        before = torch.cat([self.start[:, None], self.future[:, :-1]], dim=1)
        valid = self.valid & torch.cat([torch.ones_like(self.valid[:, :1]), self.valid[:, :-1]], dim=1)
        return (self.future - before).norm(dim=-1) > GATE_MOVED_PX, valid

    def object_gates(self, gates: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """The objects' tracked steps, flattened: their gates (from (B, T, M)), whether each
        moved, and whether it follows a tracked still step (the first predicted step has no
        step before it here)."""
        moved, valid = self.step_moved()
        after_still = torch.zeros_like(moved)
        after_still[:, 1:] = ~moved[:, :-1] & valid[:, :-1]
        objects = valid[:, :, 1:]  # robonet.data.tracks: the tool first
        return gates[:, :, 1:][objects].float(), moved[:, :, 1:][objects], after_still[:, :, 1:][objects]

    def gate_counts(self, gates: Tensor) -> np.ndarray:
        """(2, 3): for the objects' still steps, then their moving steps, the number of steps
        whose gate (B, T, M) said so (below or above one half), the summed gate, and the
        number of steps counted."""
        g, moved, _ = self.object_gates(gates)
        out = np.zeros((2, 3))
        for kind, want in enumerate((False, True)):
            here = g[moved == want]
            out[kind] = [float(((here > 0.5) == want).sum()), float(here.sum()), float(here.numel())]
        return out

    def final_errors(self, maps: Tensor) -> np.ndarray:
        """(2, 3): for the tool, then the objects, the summed last-step error and true
        displacement (pixels) of ``maps`` (B, T, M, H, W), and the number of points counted."""
        valid = self.valid[:, -1]
        error = (expected_pixels(maps[:, -1].float()) - self.future[:, -1]).norm(dim=-1)
        moved = (self.start - self.future[:, -1]).norm(dim=-1)
        out = np.zeros((2, 3))
        for kind, points in enumerate((slice(0, 1), slice(1, None))):  # robonet.data.tracks: the tool first
            v = valid[:, points]
            out[kind] = [float(error[:, points][v].sum()), float(moved[:, points][v].sum()), float(v.sum())]
        return out


def tracked_points(batch: dict, n: int, device: torch.device) -> Tracked | None:
    """The batch's :class:`Tracked`, or None when no clip in it carries tracks."""
    if "tracks" not in batch or not bool(batch["track_valid"].any()):
        return None
    tracks = batch["tracks"][:, :, 0].to(device)
    valid = batch["track_valid"][:, :, 0].to(device)
    return Tracked(start=tracks[:, n - 1], future=tracks[:, n:], valid=valid[:, n:] & valid[:, n - 1 : n])


def _trainable(model: VideoPredictor, cfg: TrainConfig) -> VideoPredictor:
    """Without tracks the maps' own heads get no gradient: frozen, so that distributed
    training does not wait for them."""
    if cfg.track_weight == 0:
        for head in (model.map_mask_head, model.map_gate):
            if head is not None:
                head.requires_grad_(False)
    return model


class VideoTask(Task):
    """The action-conditioned video predictor (docs/original.md)."""

    def build(self, start: Start | None, train_set: RoboNetDataset) -> VideoPredictor:
        cfg = self.cfg
        if start:
            model = start.model
            if cfg.use_state:  # a model trained without the state learns to read it
                model = with_state(model, cfg.target_sdim)
            if cfg.tool_points:
                model = with_tool_points(model)
            mc = model.config
            if mc.tool_points and not cfg.tool_points:
                raise RoboNetError(f"{start.path}: the model reads tool points; the run needs --tool-points")
            states = f"{mc.state_dim}-D states" if mc.use_state else "no states"
            wanted = f"{cfg.target_sdim}-D states" if cfg.use_state else "no states"
            if (mc.action_dim, states) != (cfg.target_adim, wanted):
                raise RoboNetError(f"{start.path}: model takes {mc.action_dim}-D actions and {states}; "
                                   f"the run asks for {cfg.target_adim}-D actions and {wanted}")
            # Trained on tracks, the maps get masks of their own (and their gate when it is
            # trained); they start as the frame's.
            if cfg.track_weight > 0:
                model = with_map_heads(model, gate=cfg.gate_weight > 0)
            return _trainable(model.train(), cfg)
        mc = get_config(cfg.model).replace(action_dim=cfg.target_adim, state_dim=cfg.target_sdim,
                                           use_state=cfg.use_state, image_size=cfg.img_size,
                                           tool_points=cfg.tool_points)
        if cfg.gate_weight > 0:
            mc = mc.replace(map_gate=True)
        return _trainable(VideoPredictor(mc), cfg)

    def param_groups(self, model: nn.Module) -> list[dict]:
        """A contact gate added to a trained model starts from nothing while the rest is only
        adjusted: it gets its own peak learning rate, ``gate_lr``, where the run sets one."""
        gate = model.map_gate
        if gate is None or self.cfg.gate_lr is None:
            return super().param_groups(model)
        own = {id(p) for p in gate.parameters()}
        return [{"params": [p for p in model.parameters() if id(p) not in own], "lr": self.cfg.lr},
                {"params": list(gate.parameters()), "lr": self.cfg.gate_lr}]

    def loss(self, net: nn.Module, batch: dict, device: torch.device, draw: int,
             schedule_step: float) -> tuple[Tensor, dict]:
        cfg = self.cfg
        frames, actions, states = clip_tensors(batch, device)
        prob = inverse_sigmoid(schedule_step, cfg.schedule_k)
        n = distributed.unwrap(net).config.context_frames
        tracked = tracked_points(batch, n, device) if cfg.track_weight > 0 else None
        with autocast(cfg.precision):
            rollout = net(frames, actions, **conditioning(batch, cfg, states), ground_truth_prob=prob,
                          pixel_maps=None if tracked is None else tracked.start_maps(frames.shape[-2:]))
        loss = LOSSES[cfg.loss](rollout.frames.float(), frames[:, n:])
        scalars = {"ground_truth_prob": prob}
        if cfg.use_state:
            # Open loop the model reads its own predicted states, so they must stay true.
            state = l1_loss(rollout.states, states[:, n:])
            loss = loss + cfg.state_weight * state
            scalars["state_l1"] = float(state.detach())
        if tracked is not None:
            track = track_loss(rollout.maps, tracked.future, tracked.valid, tracked.weights(cfg))
            loss = loss + cfg.track_weight * track
            scalars["track_px"] = float(track.detach())
            if cfg.gate_weight > 0:
                gate = gate_loss(rollout.map_gate, *tracked.step_moved())
                loss = loss + cfg.gate_weight * gate
                scalars["gate_bce"] = float(gate.detach())
        return loss, scalars

    @torch.no_grad()
    def validate(self, model: VideoPredictor, dataset: RoboNetDataset, device: torch.device,
                 batches: int) -> dict[str, float]:
        """Closed-loop L1 and PSNR on fixed validation clips, beside copy-last-frame's."""
        cfg = self.cfg
        model.eval()
        loader = DataLoader(dataset, batch_size=cfg.batch_size, shuffle=False)
        n = model.config.context_frames
        totals = {"l1": 0.0, "psnr": 0.0, "copy_l1": 0.0, "copy_psnr": 0.0}
        track_totals = np.zeros((2, 3))  # tool, objects: summed error, true displacement (px), count
        gate_totals = np.zeros((2, 3))  # objects' still, moving steps: gate right, summed gate, count
        count = 0
        for i, batch in enumerate(loader):
            if i >= batches:
                break
            frames, actions, states = clip_tensors(batch, device)
            tracked = tracked_points(batch, n, device)
            with autocast(cfg.precision):
                out = model(frames, actions, **conditioning(batch, cfg, states), ground_truth_prob=0.0,
                            pixel_maps=None if tracked is None else tracked.start_maps(frames.shape[-2:]))
            if tracked is not None:
                track_totals += tracked.final_errors(out.maps)
                if out.map_gate is not None:
                    gate_totals += tracked.gate_counts(out.map_gate)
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
        metrics = {k: v / max(count, 1) for k, v in totals.items()}
        for kind, (error, moved, points) in zip(("tool", "object"), track_totals, strict=True):
            if points:  # only where the clips carried tracks: no figure claims data it lacks
                metrics[f"{kind}_track_px"] = error / points
                metrics[f"{kind}_moved_px"] = moved / points
        for kind, (right, total, steps) in zip(("still", "moving"), gate_totals, strict=True):
            if steps:
                metrics[f"object_gate_{kind}_right"] = right / steps
                metrics[f"object_gate_{kind}_mean"] = total / steps
        return metrics

    def describe(self, metrics: dict[str, float]) -> str:
        line = (f"val l1 {metrics['l1']:.4f} (copy-last {metrics['copy_l1']:.4f}), "
                f"psnr {metrics['psnr']:.2f} dB (copy-last {metrics['copy_psnr']:.2f})")
        for kind in ("tool", "object"):
            if f"{kind}_track_px" in metrics:
                line += (f", {kind} pixel off by {metrics[f'{kind}_track_px']:.2f} px at the last step "
                         f"(copy-last {metrics[f'{kind}_moved_px']:.2f})")
        gates = [f"{metrics[f'object_gate_{kind}_right']:.0%} of {kind} steps" for kind in ("still", "moving")
                 if f"object_gate_{kind}_right" in metrics]
        if gates:
            line += f", object gate right on {' and '.join(gates)}"
        return line

    def visualise(self, model: VideoPredictor, dataset: RoboNetDataset, device: torch.device) -> np.ndarray:
        return prediction_grid(model, dataset, self.cfg, device)
