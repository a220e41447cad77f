"""The deterministic SAVP-style action-conditioned video predictor.

Per step the network reads one frame with the action (and optionally the state) tiled into
every encoder level, runs an encoder-decoder of strided convolutions and ConvLSTMs with skip
connections, and emits one flow field per warped source, summed coarse to fine over the
levels of ``flow_scales`` (1/8, 1/4 and 1/2 by default, 1/4 and 1/2 for ``base``; 1 adds a head at
full resolution, :mod:`robonet.models.flow_heads`); at full resolution it emits
generated pixels and compositing masks. The next frame is the masked sum of the previous
frame warped, each context frame warped, the previous frame as it was, optional CDNA
transforms of the previous frame, and the generated pixels. Designated-pixel maps go through
the same warps, kernels and masks (with nothing in the generated slot) and are renormalised;
with ``map_gate`` each map then moves only by its gate's share, the rest staying put.
Where an object's motion is known from elsewhere (an object model, :mod:`robonet.models.hybrid`),
each step composites one more source per object over the rest, frames and maps alike.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from robonet.models.cdna import apply_cdna, normalize_kernels
from robonet.models.choices import OBJECT_RADIUS
from robonet.models.compositing import composite, composite_objects, object_sources
from robonet.models.configs import PredictorConfig
from robonet.models.contact_gate import ContactGate
from robonet.models.convlstm import ConvLSTMCell, LSTMState
from robonet.models.exceptions import ModelError
from robonet.models.flow_heads import FlowHeads
from robonet.models.inputs import (
    TOOL_CHANNELS,
    action_unit,
    check_clip,
    check_predict_inputs,
    check_tool_points,
    choose_rows,
    context_maps,
    materialise,
    shared_rows,
    tile,
    tool_images,
)
from robonet.models.warping import flow_to_grid, normalize_maps, resize, sample

# Initial mask logit of the warped previous frame: the untrained model starts close to
# copy-last-frame, the baseline it has to beat, instead of a blend with grey pixels
# (4.0 left ~7% grey and tripled the initial loss; Adam moves a saturated logit anyway).
_PREVIOUS_FRAME_LOGIT = 8.0
# Sequences per chunk of a CPU predict(): small enough for the activations to stay in cache.
_CPU_CHUNK = 64


@dataclass
class Rollout:
    """Predicted future: ``frames`` (B, T, C, H, W) in [0, 1]; ``maps`` (B, T, M, H, W), each
    map summing to one (or zero once its mass has left the frame); ``states`` (B, T, S);
    ``map_mass`` (B, T, M), each map's mass after the step's warps and masks, before it was
    renormalised: 1 where the transport kept the mass, below where it lost some, above
    where backward warping copied it; ``map_gate`` (B, T, M), with ``map_gate`` in the
    config, the probability each point moved in each step (its map's share that did)."""

    frames: Tensor
    maps: Tensor | None = None
    states: Tensor | None = None
    map_mass: Tensor | None = None
    map_gate: Tensor | None = None


@dataclass
class _Transforms:
    """What one step predicts, applied alike to frames and maps."""

    grids: Tensor  # (B, F, H, W, 2) sampling grids of the warped sources
    kernels: Tensor | None  # (B, K, k, k) CDNA kernels
    masks: Tensor  # (B, S, H, W), summing to one over S
    map_masks: Tensor | None  # the maps' own (config.map_masks), else the frame's apply
    generated: Tensor  # (B, C, H, W)
    state_delta: Tensor | None  # (B, state_dim)


class VideoPredictor(nn.Module):
    """Predicts frames (and transports pixel maps) from context frames and actions."""

    def __init__(self, config: PredictorConfig):
        super().__init__()
        self.config = config
        chans = config.channels
        k = config.kernel_size
        cond = config.action_dim + (config.state_dim if config.use_state else 0)
        enc_in = [config.image_channels + (TOOL_CHANNELS if config.tool_points else 0), *chans[:-1]]
        self.enc_convs = nn.ModuleList(
            nn.Conv2d(c_in + cond, c, k, stride=2, padding=k // 2)
            for c_in, c in zip(enc_in, chans, strict=True)
        )
        self.enc_lstms = nn.ModuleList(ConvLSTMCell(c, c, k) for c in chans)
        dec = list(reversed(chans[:-1]))
        dec_in = list(reversed(chans[1:]))
        self.dec_convs = nn.ModuleList(
            nn.Conv2d(c_in + c, c, k, padding=k // 2) for c_in, c in zip(dec_in, dec, strict=True)
        )
        self.dec_lstms = nn.ModuleList(ConvLSTMCell(c, c, k) for c in dec)

        self.num_flows = 1 + (config.context_frames if config.warp_context else 0)
        self.flow_heads = FlowHeads(config, self.num_flows)
        self.register_buffer("action_unit", action_unit(config), persistent=False)
        self.pixel_features = nn.Conv2d(chans[0], config.head_channels, 3, padding=1)
        self.pixel_head = nn.Conv2d(
            config.head_channels + config.image_channels,
            config.image_channels + config.num_sources, 3, padding=1,
        )
        with torch.no_grad():
            self.pixel_head.bias[config.image_channels].fill_(_PREVIOUS_FRAME_LOGIT)
            if config.static_source:  # the unwarped previous frame, right after the warped sources
                self.pixel_head.bias[config.image_channels + self.num_flows].fill_(_PREVIOUS_FRAME_LOGIT)
        self.map_mask_head = None
        if config.map_masks:
            self.map_mask_head = nn.Conv2d(config.head_channels + config.image_channels, config.num_sources, 3,
                                           padding=1)
            nn.init.zeros_(self.map_mask_head.weight)  # the maps start with the frame's masks
            nn.init.zeros_(self.map_mask_head.bias)
        self.map_gate = ContactGate(config) if config.map_gate else None
        self.cdna_head = (
            nn.Linear(chans[-1], config.num_cdna * config.cdna_kernel_size**2)
            if config.num_cdna else None
        )
        self.state_head = nn.Linear(chans[-1] + cond, config.state_dim) if config.use_state else None

    # -- public API -----------------------------------------------------------------------

    def forward(
        self,
        frames: Tensor,
        actions: Tensor,
        states: Tensor | None = None,
        ground_truth_prob: float = 0.0,
        pixel_maps: Tensor | None = None,
        tool_points: Tensor | None = None,
    ) -> Rollout:
        """Predict frames ``context_frames..T-1`` of a training clip.

        ``frames`` (B, T, C, H, W) in [0, 1]; ``actions`` (B, T-1 or more, A); ``states``
        (B, T, S) when the config uses states. After the context, each sample's input frame
        (and state) is the ground truth with probability ``ground_truth_prob`` (scheduled
        sampling, see :func:`~robonet.models.schedule.inverse_sigmoid`), else its own
        previous prediction; 1.0 is teacher forcing, 0.0 a closed-loop rollout.
        ``pixel_maps`` (as in :meth:`predict`) are transported along, differentiably, so that
        training can supervise where designated pixels go. ``tool_points`` (B, T, 3), the
        commanded tool's footprint at every frame, when the config reads them.
        """
        n = self.config.context_frames
        t = check_clip(self.config, frames, actions, states)
        check_tool_points(self.config, tool_points, frames.shape[0], t)
        lstm = self._warm_up(frames[:, :n], actions[:, : n - 1], states, tool_points)
        return self._rollout(
            lstm,
            context=frames[:, :n],
            actions=actions[:, n - 1 : t - 1],
            state=None if states is None else states[:, n - 1],
            targets=frames[:, n:],
            target_states=None if states is None else states[:, n:],
            ground_truth_prob=ground_truth_prob,
            context_maps=None if pixel_maps is None else context_maps(pixel_maps, n, frames.shape[-2:]),
            tool_points=None if tool_points is None else tool_points[:, n:t],
        )

    @torch.no_grad()
    def predict(
        self,
        context_frames: Tensor,
        context_actions: Tensor,
        future_actions: Tensor,
        pixel_maps: Tensor | None = None,
        context_states: Tensor | None = None,
        chunk_size: int | None = None,
        tool_points: Tensor | None = None,
        object_tracks: Tensor | None = None,
        object_radius: float = OBJECT_RADIUS,
    ) -> Rollout:
        """Roll out one future per action sequence in ``future_actions`` (N, T, A).

        ``context_frames`` (N or 1, context_frames, C, H, W) in [0, 1] and
        ``context_actions`` (N or 1, context_frames - 1, A), the actions taken between them;
        a batch of 1 is shared by all N sequences (and its warm-up computed once).
        ``pixel_maps`` (N or 1, M, H, W) are probability maps at the last context frame, or
        (N or 1, context_frames, M, H, W) at each context frame. ``context_states``
        (N or 1, context_frames, S) is required when the config uses states, ``tool_points``
        (N or 1, context_frames + T, 3), the commanded tool's footprint at every context and
        predicted frame, when it reads them. ``object_tracks`` (N or 1, T + 1, K, 2): where each
        of K objects is (row, col) now and after each step; each step then mixes in the previous
        frame (and maps) moved by an object's step over what the step sweeps within
        ``object_radius`` pixels (:func:`~robonet.models.compositing.composite_objects`); the
        first K designated pixels are the objects, whose maps move by their object's step alone.
        Sequences are rolled out ``chunk_size`` at a time (default: 64 on a CPU, where a
        working set that stays in cache made 600 sequences 1.3-1.6x faster than one batch;
        all at once elsewhere). Returns the N predicted futures of T frames, with the
        transported maps.
        """
        cfg = self.config
        n = cfg.context_frames
        check_predict_inputs(cfg, context_frames, context_actions, future_actions, context_states)
        batch = future_actions.shape[0]
        check_tool_points(cfg, tool_points, batch, n + future_actions.shape[1])
        if object_tracks is not None and (object_tracks.dim() != 4 or object_tracks.shape[1] != future_actions.shape[1]
                                          + 1 or object_tracks.shape[-1] != 2):
            raise ModelError(f"object_tracks must be (N, {future_actions.shape[1] + 1}, K, 2), "
                             f"got {tuple(object_tracks.shape)}")
        maps = None if pixel_maps is None else context_maps(pixel_maps, n, context_frames.shape[-2:])
        # The context's footprints are history, the same for every sequence.
        lstm = self._warm_up(context_frames, context_actions, context_states,
                             None if tool_points is None else tool_points[:1].expand(context_frames.shape[0], -1, -1))
        if chunk_size is None:
            chunk_size = _CPU_CHUNK if future_actions.device.type == "cpu" else batch
        chunks = []
        for start in range(0, batch, chunk_size):
            rows = slice(start, min(start + chunk_size, batch))
            chunks.append(self._rollout(
                # Materialised, not views: every step then sees the same strides, so a
                # compiled step (compile_step) is not recompiled for the first one.
                [
                    None if st is None
                    else (materialise(st[0], rows, batch), materialise(st[1], rows, batch))
                    for st in lstm
                ],
                context=shared_rows(context_frames, rows, batch),
                actions=future_actions[rows],
                state=None if context_states is None
                else shared_rows(context_states[:, -1], rows, batch),
                context_maps=None if maps is None else shared_rows(maps, rows, batch),
                tool_points=None if tool_points is None else shared_rows(tool_points[:, n:], rows, batch),
                object_tracks=None if object_tracks is None else shared_rows(object_tracks, rows, batch),
                object_radius=object_radius,
            ))
        return Rollout(
            frames=torch.cat([c.frames.float() for c in chunks]),
            maps=None if maps is None else torch.cat([c.maps.float() for c in chunks]),
            states=None if chunks[0].states is None
            else torch.cat([c.states.float() for c in chunks]),
            map_mass=None if maps is None else torch.cat([c.map_mass.float() for c in chunks]),
            map_gate=None if chunks[0].map_gate is None else torch.cat([c.map_gate.float() for c in chunks]),
        )

    def compile_step(self, **options: object) -> VideoPredictor:
        """Compile the per-frame computation with ``torch.compile`` (in place; returns self).

        Only the step is compiled, not the rollout loop, so a new horizon does not recompile;
        what it buys on a CPU is the fusion of the elementwise work (LSTM gates, warps,
        compositing). Needs a C++ compiler; the first rollout pays the compile time.
        """
        self._step = torch.compile(self._step, **options)
        return self

    # -- recurrence -----------------------------------------------------------------------

    def _warm_up(
        self, frames: Tensor, actions: Tensor, states: Tensor | None, tool_points: Tensor | None = None
    ) -> list[LSTMState | None]:
        """Feed context frames 0..n-2 with their actions (and the footprints the actions led
        to, frames 1..n-1); only the LSTM states are kept."""
        lstm: list[LSTMState | None] = [None] * (len(self.enc_lstms) + len(self.dec_lstms))
        for t in range(frames.shape[1] - 1):
            state = None if states is None else states[:, t]
            guide = None if tool_points is None else tool_points[:, t + 1]
            _, lstm = self._trunk(frames[:, t], self._condition(actions[:, t], state), lstm, guide)
        return lstm

    def _rollout(
        self,
        lstm: list[LSTMState | None],
        context: Tensor,
        actions: Tensor,
        state: Tensor | None,
        context_maps: Tensor | None = None,
        targets: Tensor | None = None,
        target_states: Tensor | None = None,
        ground_truth_prob: float = 0.0,
        tool_points: Tensor | None = None,
        object_tracks: Tensor | None = None,
        object_radius: float = OBJECT_RADIUS,
    ) -> Rollout:
        """Predict one frame per action, starting from the last context frame; ``tool_points``
        (B, T, 3) are the footprints each action leads to, ``object_tracks`` (B, T + 1, K, 2)
        where objects whose motion is known go (:meth:`predict`)."""
        frame = context[:, -1].contiguous()
        maps = None if context_maps is None else context_maps[:, -1].contiguous()
        frames, all_maps, all_states, all_mass, all_gates = [], [], [], [], []
        for t in range(actions.shape[1]):
            cond = self._condition(actions[:, t], state)
            frame, maps, mass, gate, state_delta, lstm = self._step(
                frame, cond, lstm, context, maps, context_maps,
                None if tool_points is None else tool_points[:, t],
                None if object_tracks is None else (object_tracks[:, t], object_tracks[:, t + 1], object_radius),
            )
            frames.append(frame)
            if state_delta is not None:
                state = state + state_delta
                all_states.append(state)
            if maps is not None:
                all_maps.append(maps)
                all_mass.append(mass)
            if gate is not None:
                all_gates.append(gate)
            if targets is not None and ground_truth_prob > 0.0 and t + 1 < actions.shape[1]:
                use_truth = choose_rows(frame.shape[0], ground_truth_prob, frame.device)
                frame = torch.where(use_truth.view(-1, 1, 1, 1), targets[:, t], frame)
                if state is not None:
                    state = torch.where(use_truth.view(-1, 1), target_states[:, t], state)
        return Rollout(
            frames=torch.stack(frames, dim=1),
            maps=torch.stack(all_maps, dim=1) if all_maps else None,
            states=torch.stack(all_states, dim=1) if all_states else None,
            map_mass=torch.stack(all_mass, dim=1) if all_mass else None,
            map_gate=torch.stack(all_gates, dim=1) if all_gates else None,
        )

    def _step(
        self,
        frame: Tensor,
        cond: Tensor,
        lstm: list[LSTMState | None],
        context: Tensor,
        maps: Tensor | None,
        context_maps: Tensor | None,
        guide: Tensor | None = None,
        objects: tuple[Tensor, Tensor, float] | None = None,
    ) -> tuple[Tensor, Tensor | None, Tensor | None, Tensor | None, Tensor | None, list[LSTMState | None]]:
        """One predicted frame, the maps moved alike, their mass before renormalising and
        their gates (with ``map_gate``), the state change and the LSTM states. ``objects``: where
        known objects are now and after the step (B, K, 2 each), and the radius of their sources."""
        levels, lstm = self._trunk(frame, cond, lstm, guide)
        tf = self._transforms(levels, frame, cond, with_maps=maps is not None)
        predicted = self._render(tf, frame, context, tf.generated, "border")
        sources = None if objects is None else object_sources(objects[0], objects[1], frame.shape[-2:], objects[2])
        if sources is not None:
            predicted = composite_objects(frame, predicted, sources, "border")
        before = maps
        mass = gate = None
        if maps is not None:
            moved = tf if tf.map_masks is None else replace(tf, masks=tf.map_masks)
            rendered = self._render(moved, maps, context_maps, torch.zeros_like(maps), "zeros")
            mass = rendered.sum(dim=(-2, -1))
            if self.map_gate is None:
                maps = normalize_maps(rendered)
            else:
                gate = self.map_gate(levels, frame, cond[:, : self.config.action_dim], maps)
                share = gate[..., None, None]
                mass = gate * mass + (1 - gate) * maps.sum(dim=(-2, -1))
                maps = normalize_maps(share * normalize_maps(rendered) + (1 - share) * maps)
            if sources is not None:
                maps = normalize_maps(composite_objects(before, maps, sources, "zeros", own_maps=True))
        return predicted, maps, mass, gate, tf.state_delta, lstm

    def _condition(self, action: Tensor, state: Tensor | None) -> Tensor:
        """The per-step vector tiled into the feature maps: action, then state if used."""
        if action.shape[-1] != self.config.action_dim:
            raise ModelError(f"actions have {action.shape[-1]} dims, the config expects {self.config.action_dim}")
        action = action / self.action_unit.to(action.dtype)
        return action if state is None else torch.cat([action, state], dim=-1)

    def _trunk(
        self, frame: Tensor, cond: Tensor, lstm: list[LSTMState | None], guide: Tensor | None = None
    ) -> tuple[list[Tensor], list[LSTMState | None]]:
        """Encoder-decoder pass: the features of every level, coarsest (the bottleneck) to
        finest (half resolution), and the new LSTM states. ``guide`` (B, 3): the footprint
        the step's action leads to, drawn beside the frame."""
        x = frame if guide is None else torch.cat([frame, tool_images(guide, frame.shape[-2:], frame.dtype)], dim=1)
        if self.enc_convs[0].weight.is_contiguous(memory_format=torch.channels_last):
            x = x.contiguous(memory_format=torch.channels_last)
        new_lstm: list[LSTMState | None] = []
        skips = []
        enc_states = lstm[: len(self.enc_lstms)]
        for conv, cell, st in zip(self.enc_convs, self.enc_lstms, enc_states, strict=True):
            x = F.leaky_relu(conv(torch.cat([x, tile(cond, x)], dim=1)), 0.2)
            x, st = cell(x, st)
            new_lstm.append(st)
            skips.append(x)
        levels = [x]
        dec_states = lstm[len(self.enc_lstms):]
        for conv, cell, st, skip in zip(
            self.dec_convs, self.dec_lstms, dec_states, reversed(skips[:-1]), strict=True
        ):
            x = F.interpolate(x, size=skip.shape[-2:], mode="nearest")
            x = F.leaky_relu(conv(torch.cat([x, skip], dim=1)), 0.2)
            x, st = cell(x, st)
            new_lstm.append(st)
            levels.append(x)
        return levels, new_lstm

    def _transforms(self, levels: list[Tensor], frame: Tensor, cond: Tensor, with_maps: bool) -> _Transforms:
        """Heads: flows (upsampled to full size), CDNA kernels, masks (the maps' own only when
        ``with_maps``: a frames-only rollout need not pay for them), generated pixels."""
        b, c, h, w = frame.shape
        features, bottleneck = levels[-1], levels[0]
        pixel = resize(F.leaky_relu(self.pixel_features(features), 0.2), (h, w))
        head_in = torch.cat([pixel, frame.to(pixel.dtype)], dim=1)
        flows = self.flow_heads.flows(levels, head_in, cond[:, : self.config.action_dim])
        grids = flow_to_grid(flows.unflatten(1, (self.num_flows, 2)).flatten(0, 1))
        out = self.pixel_head(head_in).float()
        map_masks = None
        if self.map_mask_head is not None and with_maps:
            # Over the moved sources only: a designated pixel's probability cannot be generated,
            # so none is lost to the generated image (a map that lost its mass there was
            # rescaled from almost nothing, and the from-scratch run diverged at step 214).
            logits = out[:, c:] + self.map_mask_head(head_in).float()
            map_masks = logits.index_fill(1, torch.tensor([logits.shape[1] - 1]), float("-inf")).softmax(dim=1)
        pooled = bottleneck.float().mean(dim=(-2, -1))
        kernels = None
        if self.cdna_head is not None:
            size = self.config.cdna_kernel_size
            raw = self.cdna_head(pooled).float().view(b, self.config.num_cdna, size, size)
            kernels = normalize_kernels(raw)
        delta = None
        if self.state_head is not None:
            delta = self.state_head(torch.cat([pooled, cond.float()], dim=-1)).float()
        return _Transforms(
            grids=grids.view(b, self.num_flows, h, w, 2),
            kernels=kernels,
            masks=out[:, c:].softmax(dim=1),
            map_masks=map_masks,
            generated=torch.sigmoid(out[:, :c]),
            state_delta=delta,
        )

    def _render(
        self, tf: _Transforms, previous: Tensor, context: Tensor, generated: Tensor,
        padding_mode: str,
    ) -> Tensor:
        """Composite the transformed ``previous`` and ``context`` images with ``generated``."""
        sources = previous.unsqueeze(1)
        if self.config.warp_context:
            sources = torch.cat([sources, context.to(previous.dtype)], dim=1)
        b, f = sources.shape[:2]
        # All warps of a step in one grid_sample call: sources and grids folded into the batch.
        warped = sample(sources.flatten(0, 1), tf.grids.flatten(0, 1), padding_mode)
        # Compositing is linear: mixing each group of candidates separately saves
        # concatenating full-size copies of all of them.
        out = composite(warped.unflatten(0, (b, f)), tf.masks[:, :f])
        if self.config.static_source:
            out = torch.addcmul(out, previous.to(out.dtype), tf.masks[:, f : f + 1])
            f += 1
        if tf.kernels is not None:
            out = out + composite(apply_cdna(previous, tf.kernels), tf.masks[:, f:-1])
        return torch.addcmul(out, generated.to(out.dtype), tf.masks[:, -1:])
