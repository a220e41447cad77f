"""Named sizes of the video predictor, as dataclasses in a registry."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from robonet.models.exceptions import ModelError

# RoboNet's exploration std of dx, dy (m), dz (m) and dyaw (rad) per step: the unit of actions.
ACTION_STD = (0.035, 0.035, 0.08, 0.1745)


@dataclass(frozen=True)
class PredictorConfig:
    """Architecture of :class:`~robonet.models.predictor.VideoPredictor`.

    ``channels`` lists the encoder widths from the first (H/2 x W/2) level down to the
    bottleneck; each level halves the resolution (H and W divisible by ``2 ** len(channels)``
    keep the levels exactly aligned). The model is fully convolutional: ``image_size`` is the
    size its cost figures are quoted at, not a limit.

    ``flow_scales`` are the levels (downsampling factors: 1 = full resolution, 2 = half, 8 =
    1/8) that each emit a flow field; coarse to fine, each is upsampled (vectors rescaled) and added to
    the next. A flow from the half-resolution level alone learns to copy the last frame: a
    bilinear warp only sees an error gradient within a pixel of an edge, while the arm moves
    about 5 px a step at 48x64, and any stray flow on the textured table costs loss. Coarse
    levels make the flow coherent over the moving part (docs/models.md, "Learning motion").
    ``static_source`` adds the previous frame unwarped as a source of its own (the
    "background" of Finn et al.'s CDNA): the warped previous frame then need not serve the
    static table too, so a coherent coarse flow can move the arm while the masks keep the
    textured table where it was. Both start at the same mask logit; with zero flow they are
    the same image, so the untrained model still copies the last frame.
    ``action_scale`` divides each action dimension before it is tiled into the features
    (RoboNet's exploration std for x, y, z, yaw; later dimensions are left as they are), so
    the network sees actions of unit size rather than metres.
    ``action_flow`` makes each flow head emit, per pixel, an offset and two flows per action
    dimension, weighted by the positive and the negative part of the step's (scaled) action:
    the arm's image motion is about linear in a small commanded displacement, so the network
    has to learn where and how pixels respond (an image Jacobian of the view), not to
    multiply by the action itself, which a stack of convolutions with the action added as
    input channels learns slowly (with additive conditioning the flows stayed under 0.05 px
    in the lab). The two signs let a response be one-sided, as contact is: a push towards an
    object moves it, the same motion away leaves it.
    ``map_masks`` gives designated-pixel maps compositing masks of their own: the frame's
    mask logits plus a correction from a head that starts at zero (so the maps first move as
    the image does) and learns only from the track loss. With one mask for both, a pixel the
    arm moves over must come from the warped frame in the image, so the object's mass under
    it went with the arm; and where the tool pulls away 1-2 px from an object, the mask that
    moves the tool's edge dragged the object's pixel too (docs/models.md). The maps' masks
    leave out the generated image: a pixel's probability can be moved, never generated. Off
    by default: trained from scratch with them, ``base`` learned almost nothing of the frames
    (+0.08 dB over copy-last, against +1.96 without them; docs/models.md, round 4). Fine-tuning
    on tracks adds them (:func:`~robonet.models.loading.with_map_heads`).
    ``map_gate`` adds a contact gate to each designated pixel's map
    (:class:`~robonet.models.contact_gate.ContactGate`): it reads the features and the frame
    under the map, a glimpse of the frame around its point, the scene's bottleneck and the
    step's action, and says how likely the point moves in this step; the map is then that
    share of its transported self plus the rest left where it was. Without it an object's pixel moves
    through the same flow field as the tool passing beside it, and the planner found plans
    whose sweeps move a still object's pixel as far as a real push (docs/models.md, rounds
    9-12). Training from the simulator's tracks supervises the gate with whether each point
    moved in each step (``TrainConfig.gate_weight``); it starts open, so a model it is added
    to first moves its maps as before. It changes only the maps, never the frames.

    ``tool_points`` gives the encoder, beside each input frame, two images of where the
    commanded tool will be after the step's action: a blob at its footprint on the table and
    the same blob times how low it is (:func:`robonet.data.tracks.footprints`). The planner
    computes them from the actions it tries and the calibrated camera, so the model need not
    guess, from a frame that barely shows height, whether the tool is down at the object.
    """

    name: str
    channels: tuple[int, ...] = (16, 32, 64)
    kernel_size: int = 3
    image_size: tuple[int, int] = (48, 64)
    image_channels: int = 3
    action_dim: int = 4
    state_dim: int = 5
    use_state: bool = False
    context_frames: int = 2
    warp_context: bool = True
    num_cdna: int = 0
    cdna_kernel_size: int = 5
    head_channels: int = 8
    flow_scales: tuple[int, ...] = (2, 4, 8)
    action_scale: tuple[float, ...] = ACTION_STD
    static_source: bool = True
    action_flow: bool = True
    map_masks: bool = False
    map_gate: bool = False
    tool_points: bool = False

    def __post_init__(self) -> None:
        if self.context_frames < 1:
            raise ModelError(f"context_frames must be at least 1, got {self.context_frames}")
        if not self.channels:
            raise ModelError("channels must name at least one level")
        levels = {2**i for i in range(len(self.channels) + 1)}
        if not self.flow_scales or not set(self.flow_scales) <= levels:
            raise ModelError(f"flow_scales must be among the levels {sorted(levels)}, got {self.flow_scales}")
        if any(s <= 0 for s in self.action_scale):
            raise ModelError(f"action_scale must be positive, got {self.action_scale}")

    def replace(self, **changes: object) -> PredictorConfig:
        """A copy with some fields changed (e.g. ``action_dim`` for a robot with a gripper)."""
        return dataclasses.replace(self, **changes)

    @property
    def num_sources(self) -> int:
        """Candidate images the masks mix: previous frame warped, context frames warped, the
        previous frame unwarped, CDNA, generated."""
        return 2 + (self.context_frames if self.warp_context else 0) + self.static_source + self.num_cdna


# Fields added after the first checkpoints were written, with the values those had.
LEGACY_DEFAULTS: dict[str, object] = {"flow_scales": (2,), "action_scale": (), "static_source": False,
                                      "action_flow": False, "map_masks": False}


@dataclass(frozen=True)
class InverseConfig:
    """Architecture of :class:`InverseModel`.

    ``channels`` are the encoder widths, each convolution halving the resolution;
    ``hidden`` the width of the head's two layers. ``image_size`` (H, W) fixes the head's
    input size: H and W divisible by ``2 ** len(channels)``. ``difference_gain`` scales the
    goal-minus-current channel (5 instead of 1 did not shorten the initial plateau in a
    one-camera trial, so it stays 1).
    """

    name: str = "inverse"
    channels: tuple[int, ...] = (32, 64, 64, 64)
    hidden: int = 256
    image_size: tuple[int, int] = (48, 64)
    image_channels: int = 3
    action_dim: int = 4
    context_frames: int = 2
    difference_gain: float = 1.0

    def __post_init__(self) -> None:
        if self.context_frames < 1:
            raise ModelError(f"context_frames must be at least 1, got {self.context_frames}")
        if not self.channels:
            raise ModelError("channels must name at least one layer")
        scale = 2 ** len(self.channels)
        if self.image_size[0] % scale or self.image_size[1] % scale:
            raise ModelError(f"image_size {self.image_size} must be divisible by {scale}")

    def replace(self, **changes: object) -> InverseConfig:
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class ObjectMotionConfig:
    """Architecture of :class:`~robonet.models.object_motion.ObjectMotionModel`.

    ``glimpse`` is the side of the crop around the object (pixels at ``image_size``, odd, at
    least 5); ``offset_scale`` and ``step_scale`` (pixels) are the units its step network
    sees the tool's offsets and the object's displacements in, so its inputs and outputs are
    of unit size at 48x64. ``context_frames`` is 1: it reads the current frame only.
    ``planner_step`` is no part of the network: the largest step in x and y (metres) that its
    pushing planner takes unless told otherwise. Gentle pushes are the predictable ones; at
    1.5 cm it planned best (docs/models.md, round 21). ``step_bound`` (pixels, None: none)
    softly bounds the object's predicted step: the step feeds back into the next one, and
    unbounded that loop made a few samples' predictions run to infinity and stop training
    (docs/models.md, rounds 26-27). None keeps the checkpoints trained before it as they were.
    """

    name: str = "object"
    image_size: tuple[int, int] = (48, 64)
    image_channels: int = 3
    glimpse: int = 9
    embed: int = 16
    hidden: int = 256
    layers: int = 3
    offset_scale: float = 8.0
    step_scale: float = 2.0
    context_frames: int = 1
    planner_step: float = 0.015
    step_bound: float | None = None

    def __post_init__(self) -> None:
        if self.planner_step <= 0:
            raise ModelError(f"planner_step must be positive, got {self.planner_step}")
        if self.step_bound is not None and self.step_bound <= 0:
            raise ModelError(f"step_bound must be positive pixels or None, got {self.step_bound}")
        if self.glimpse < 5 or self.glimpse % 2 == 0:
            raise ModelError(f"glimpse must be odd and at least 5, got {self.glimpse}")
        if self.layers < 1 or self.hidden < 1 or self.embed < 1:
            raise ModelError("layers, hidden and embed must be positive")
        if self.context_frames != 1:
            raise ModelError(f"the object model reads one frame, got context_frames={self.context_frames}")

    def replace(self, **changes: object) -> ObjectMotionConfig:
        return dataclasses.replace(self, **changes)


# Every named model config, of every kind: `robonet model list`, `--model NAME`,
# `get_config(NAME)` and the training tasks all read this one registry.
ModelConfig = PredictorConfig | InverseConfig | ObjectMotionConfig
_REGISTRY: dict[str, ModelConfig] = {}


def register_config(config: ModelConfig) -> ModelConfig:
    """Add ``config`` to the registry under its name (replacing one of the same name)."""
    _REGISTRY[config.name] = config
    return config


def get_config(name: str) -> ModelConfig:
    """The registered config called ``name``; :class:`ModelError` names the known ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise ModelError(f"unknown model config {name!r} (known: {known})") from None


def config_names() -> list[str]:
    """Names of the registered configs, in registration order."""
    return list(_REGISTRY)


# Model kind (a checkpoint's ``model_kind``) -> its config class.
CONFIG_CLASSES: dict[str, type[ModelConfig]] = {"video": PredictorConfig, "inverse": InverseConfig,
                                                 "object": ObjectMotionConfig}


def kind_of_config(config: ModelConfig) -> str:
    """"video", "inverse" or "object": the kind of model ``config`` builds."""
    return next(kind for kind, cls in CONFIG_CLASSES.items() if isinstance(config, cls))


# For tests and demos: seconds to overfit a few clips on two cores.
TINY = register_config(PredictorConfig(name="tiny", channels=(8, 16, 16), head_channels=4))
# For CPU training and planning: about 0.1 GMAC per predicted 48x64 frame (docs/original.md).
# No 1/8 flow: at 48x64 its 8 px cells span the tool and an object beside it, so the arm's
# flow carried the object's pixel; without it every transport figure improved and the
# learned planner first succeeded (docs/models.md, round 4).
BASE = register_config(PredictorConfig(name="base", channels=(16, 32, 64), flow_scales=(2, 4)))
# base with a flow head at full resolution on the frame's own pixels, so that a flow's edge can
# fall between the tool and an object 1-2 px from it (docs/models.md, round 7).
BASE_FULLRES = register_config(BASE.replace(name="base-fullres", flow_scales=(1, 2, 4)))
# For a GPU: ten times the arithmetic, CDNA kernels on top of the flow.
LARGE = register_config(
    PredictorConfig(name="large", channels=(64, 128, 256), num_cdna=4, head_channels=32)
)
# About 10M multiply-adds per 48x64 sample: a training step of 32 in about 55 ms on one core (float32).
INVERSE = register_config(InverseConfig())
OBJECT = register_config(ObjectMotionConfig())
