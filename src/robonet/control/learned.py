"""A trained video model as the planner's :class:`~robonet.planning.interface.Predictor`."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from robonet.control.push_config import PUSH_STEP
from robonet.errors import ConfigError
from robonet.models.ensemble import ModelEnsemble
from robonet.models.exceptions import ModelError
from robonet.models.hybrid import HybridVideoPredictor
from robonet.models.object_motion import ObjectMotionModel
from robonet.models.pixel_maps import expected_pixels, point_maps
from robonet.models.precision import autocast
from robonet.models.predictor import Rollout, VideoPredictor


@dataclass
class LearnedRollout:
    frames: Tensor | None  # None from a model that predicts no frames (the object model)
    maps: Tensor | None
    map_mass: Tensor | None = None  # each map's mass before renormalising (Rollout.map_mass)
    member_maps: Tensor | None = None  # (K, N, T, M, H, W): an ensemble's models' own maps


class _OneModel:
    """What the planner reads of any one model: the frame size it plans at and how many frames it reads."""

    model: torch.nn.Module

    @property
    def image_size(self) -> tuple[int, int]:
        return tuple(self.model.config.image_size)  # type: ignore[return-value]

    @property
    def context_frames(self) -> int:
        return int(self.model.config.context_frames)


class LearnedPredictor(_OneModel):
    """Runs the model's batched ``predict`` under ``precision`` ("auto": bf16 autocast where
    the CPU has native bf16, else float32).

    The pixel maps come back as float32 for the planner's costs; the frames stay in the
    model's precision, since converting 600 predicted videos costs time the designated-pixel
    cost does not need (the goal-image cost converts what it uses)."""

    def __init__(self, model: VideoPredictor, precision: str = "auto"):
        self.model, self.precision = model.eval(), precision

    @property
    def reads_tool_points(self) -> bool:
        return bool(self.model.config.tool_points)

    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None) -> LearnedRollout:
        """``context_states`` and ``tool_points`` go to a model that reads them (it raises
        without them) and are dropped for one that does not; of the footprints the video model
        reads (row, col, lowness), not the heading."""
        with autocast(self.precision):
            out = self._rollout(context_frames, context_actions, future_actions, pixel_maps,
                                context_states if self.model.config.use_state else None, tool_points)
        if out.maps is None:
            return LearnedRollout(out.frames, None)
        return LearnedRollout(out.frames, out.maps.float(), out.map_mass.float())

    def _rollout(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                 pixel_maps: Tensor | None, context_states: Tensor | None, tool_points: Tensor | None) -> Rollout:
        points = tool_points[..., :3] if self.model.config.tool_points and tool_points is not None else None
        return self.model.predict(context_frames, context_actions, future_actions, pixel_maps=pixel_maps,
                                  context_states=context_states, tool_points=points)


class HybridLearnedPredictor(LearnedPredictor):
    """A :class:`~robonet.models.hybrid.HybridVideoPredictor` as the planner's predictor: the
    video model's frames and maps, with its designated objects moved by the object models.
    ``objects``: how many of the leading designated pixels are objects (None: all); the others
    (a point on the tool) move by the video model's warps."""

    def __init__(self, model: HybridVideoPredictor, precision: str = "auto", objects: int | None = None):
        super().__init__(model, precision)  # type: ignore[arg-type]
        self.objects = objects

    @property
    def reads_tool_points(self) -> bool:
        return True

    def _rollout(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                 pixel_maps: Tensor | None, context_states: Tensor | None, tool_points: Tensor | None) -> Rollout:
        # The object models read the footprints' heading too, so they go whole.
        return self.model.predict(context_frames, context_actions, future_actions, pixel_maps, tool_points,
                                  context_states, self.objects)


class ObjectMotionPredictor(_OneModel):
    """An :class:`~robonet.models.object_motion.ObjectMotionModel` as the planner's predictor:
    each designated pixel's track from the commanded footprints of every sampled sequence and
    a glimpse of the current frame, returned as point maps so the planner's cost is the same.
    It predicts no frames."""

    def __init__(self, model: ObjectMotionModel):
        self.model = model.eval()

    reads_tool_points = True

    @torch.no_grad()
    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None) -> LearnedRollout:
        """``pixel_maps`` (1, M, H, W) and ``tool_points`` (N, context + T, 4) are required: the
        model moves the designated pixels by the tool's path
        (:data:`~robonet.data.tracks.FOOTPRINT_COLUMNS`)."""
        if pixel_maps is None or tool_points is None:
            raise ModelError("the object model needs the designated pixels' maps and the tool's footprints")
        horizon = future_actions.shape[1]
        track = self.model.track(context_frames[0, -1], expected_pixels(pixel_maps[0].float()),
                                 tool_points[:, -(horizon + 1):])  # the path now, then after each step
        return LearnedRollout(None, point_maps(track, self.image_size))


class EnsemblePredictor:
    """Several video models as one predictor: their designated-pixel maps are averaged.

    The designated-pixel cost is the expected distance under a map, so under the mixture it
    is the members' mean cost: a plan looks cheap only if every member predicts it works. The
    learned planner's failure is phantom pushes, a sweep past the object that one model reads
    as a push (docs/models.md, round 9); where models trained on other data or seeds do not
    share the error, the average stops rewarding it. Each member's maps come back too
    (``member_maps``), for a planner that charges for their disagreement
    (:func:`~robonet.planning.costs.disagreement_cost`). The frames are the first member's."""

    def __init__(self, members: Sequence[LearnedPredictor]):
        if not members:
            raise ModelError("an ensemble needs at least one model")
        for attr in ("image_size", "context_frames"):
            values = {getattr(m, attr) for m in members}
            if len(values) > 1:
                raise ModelError(f"the ensemble's models differ in {attr.replace('_', ' ')}: {sorted(values)}")
        self.members = list(members)

    @property
    def image_size(self) -> tuple[int, int]:
        return self.members[0].image_size

    @property
    def context_frames(self) -> int:
        return self.members[0].context_frames

    @property
    def reads_tool_points(self) -> bool:
        return any(m.reads_tool_points for m in self.members)

    def predict(self, context_frames: Tensor, context_actions: Tensor, future_actions: Tensor,
                pixel_maps: Tensor | None = None, context_states: Tensor | None = None,
                tool_points: Tensor | None = None) -> LearnedRollout:
        outs = [m.predict(context_frames, context_actions, future_actions, pixel_maps, context_states, tool_points)
                for m in self.members]
        if outs[0].maps is None:
            return outs[0]
        maps = torch.stack([o.maps for o in outs])
        masses = [o.map_mass for o in outs]  # an object model's maps have no mass before renormalising
        mass = None if any(m is None for m in masses) else torch.stack(masses).mean(0)
        return LearnedRollout(outs[0].frames, maps.mean(0), mass, maps)


def checkpoint_list(ckpts: str | os.PathLike) -> list[str]:
    """The checkpoints a learned planner's ``ckpt`` names: one path, or several comma-separated
    (an :class:`EnsemblePredictor`)."""
    return [c for c in str(ckpts).split(",") if c]


def model_count(ckpts: str | os.PathLike) -> int:
    """How many models ``ckpts`` names: one per checkpoint, an ensemble's file its members."""
    from robonet.models.loading import member_states, read_state

    return sum(len(member_states(read_state(name), name)) for name in checkpoint_list(ckpts))


def planner_step(ckpt: str | None, given: float | None, default: float = PUSH_STEP) -> float:
    """The learned planner's largest step in x and y: ``given``, else the one the checkpoint's
    object model records (``ObjectMotionConfig.planner_step``; an ensemble's or a hybrid's must agree), else
    ``default``, the benchmark's (a video model records none)."""
    from robonet.models.loading import model_config, object_states, read_state

    if given is not None or not ckpt:
        return default if given is None else given
    steps = set()
    for name in checkpoint_list(ckpt):
        for state in object_states(read_state(name), name):
            steps.add(model_config(state, name).planner_step)
    if len(steps) > 1:
        listed = ", ".join(map(str, sorted(steps)))
        raise ConfigError(f"the ensemble's object models plan with different steps ({listed} m): name one")
    return steps.pop() if steps else default


def load_predictor(ckpt: str | os.PathLike, precision: str = "auto", gate_sharpness: float = 1.0
                   ) -> LearnedPredictor | ObjectMotionPredictor | EnsemblePredictor:
    """The planner's predictor from a video-model or object-model checkpoint, or an ensemble's
    file (:class:`~robonet.models.ensemble.ModelEnsemble`); ``gate_sharpness`` multiplies a
    video model's contact-gate logits (:class:`~robonet.models.contact_gate.ContactGate`)."""
    from robonet.models.loading import load_model

    model, _ = load_model(ckpt)
    if isinstance(model, ModelEnsemble):
        return EnsemblePredictor([predictor_of(m, f"{ckpt} (model {i})", precision, gate_sharpness)
                                  for i, m in enumerate(model.members)])
    return predictor_of(model, str(ckpt), precision, gate_sharpness)


def predictor_of(model: torch.nn.Module, source: str, precision: str = "auto",
                 gate_sharpness: float = 1.0) -> LearnedPredictor | ObjectMotionPredictor:
    """One loaded model as the planner's predictor (``source`` names it in errors)."""
    if isinstance(model, HybridVideoPredictor):
        _sharpen(model.video, source, gate_sharpness)
        return HybridLearnedPredictor(model, precision)
    if isinstance(model, ObjectMotionModel):
        if gate_sharpness != 1.0:
            raise ModelError(f"{source}: an object model has no contact gate to sharpen")
        return ObjectMotionPredictor(model)
    if not isinstance(model, VideoPredictor):
        raise ModelError(f"{source}: an inverse model; the planner needs a video model")
    _sharpen(model, source, gate_sharpness)
    return LearnedPredictor(model, precision)


def _sharpen(model: VideoPredictor, source: str, gate_sharpness: float) -> None:
    if gate_sharpness != 1.0:
        if model.map_gate is None:
            raise ModelError(f"{source}: the model has no contact gate to sharpen (trained without --gate-weight)")
        model.map_gate.sharpness = gate_sharpness
