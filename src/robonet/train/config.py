"""Everything a training run needs to know, as one dataclass that checkpoints carry."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from robonet.errors import ConfigError
from robonet.flags import option
from robonet.models.choices import LOSS_NAMES, PRECISIONS

# A point counts as moved in a step beyond this many pixels (at 48x64: an object at rest moves
# a few thousandths of a pixel, one pushed 0.2-3 px; docs/models.md, round 13).
GATE_MOVED_PX = 0.25


@dataclass
class TrainConfig:
    """A video-prediction training run (the original's settings by default, docs/original.md).

    ``where`` is a catalog query selecting the trajectories; ``steps`` optimiser updates, the
    learning rate annealed linearly from ``lr`` to 0; scheduled sampling feeds the ground
    truth with probability ``k / (k + exp(step / k))``. With ``budget_minutes`` the run is
    one of fixed compute instead: the learning rate anneals and the sampling schedule runs
    over the wall-clock budget (its drop at 40% of it), and the run stops when the budget is
    spent (``steps`` is then only an upper bound). ``track_weight`` > 0 adds, per pixel of
    error, the distance between where the model carries the tool's and objects' designated
    pixels and where they went, on files that carry pixel tracks (:mod:`robonet.data.tracks`);
    ``object_track_weight`` weighs the objects' points against the tool's, and
    ``moved_track_weight`` multiplies that again for an object the world moved more than a
    pixel within the clip (most clips leave the objects at rest, and an L1 on where they end
    rewards predicting little motion when unsure). ``gate_weight`` > 0 gives the maps a
    contact gate (``PredictorConfig.map_gate``) and adds, at that weight, its cross-entropy
    against whether each tracked point moved more than ``GATE_MOVED_PX`` in each step.
    """

    data: str = field(default="", metadata=option("collection directory or fsspec URL"))
    out: str = field(default="runs/video", metadata=option("run directory (checkpoints, logs, GIFs)"))
    model: str = field(default="base", metadata=option("model config name (robonet model list)"))
    where: str | None = field(default=None, metadata=option("catalog query, e.g. \"robot != 'kuka'\""))
    load_T: int = field(default=15, metadata=option("frames per training clip", flag="load-t"))
    img_size: tuple[int, int] = field(default=(48, 64), metadata=option("frame size"))
    target_adim: int = field(default=4, metadata=option("action dimensions the model sees", flag="adim"))
    target_sdim: int = field(default=5, metadata=option("state dimensions the model sees", flag="sdim"))
    use_state: bool = field(default=False, metadata=option("condition on the robot's state too"))
    state_weight: float = field(default=1.0, metadata=option(
        "weight of the L1 error of the predicted states, with --use-state (the planner feeds them back)"))
    tool_points: bool = field(default=False, metadata=option(
        "draw the commanded tool's footprint beside each frame (files with camera matrices; the planner "
        "computes it for the actions it tries)"))
    batch_size: int = 16
    steps: int = field(default=2000, metadata=option("optimiser updates (an upper bound with --minutes)"))
    lr: float | None = field(default=None, metadata=option(
        "peak learning rate, annealed linearly to 0 (default: the model kind's, 1e-3 video, 3e-4 inverse)"))
    grad_clip: float = field(default=1.0, metadata=option("gradient norm clip"))
    loss: str = field(default="l1", metadata=option("frame loss", choices=LOSS_NAMES))
    track_weight: float = field(default=0.0, metadata=option(
        "weight per pixel of designated-pixel error, on files with simulator tracks"))
    object_track_weight: float = field(default=1.0, metadata=option("the objects' points against the tool's in "
                                                                    "that error"))
    moved_track_weight: float = field(default=1.0, metadata=option(
        "a further factor on an object's points in clips where the object moved more than 1 px"))
    gate_weight: float = field(default=0.0, metadata=option(
        "weight of the maps' contact gate's cross-entropy against whether each tracked point moved in a step "
        "(> 0 adds the gate; needs --track-weight)"))
    gate_lr: float | None = field(default=None, metadata=option(
        "peak learning rate of the contact gate (default: --lr's); a gate added to a trained model starts "
        "from nothing"))
    schedule_k: float = field(default=900.0, metadata=option("scheduled sampling's k"))
    precision: str = field(default="auto", metadata=option(
        "auto: bf16 where the CPU has native bf16 (AMX, AVX-512 BF16), else fp32", choices=PRECISIONS))
    channels_last: bool = field(default=True, metadata=option("channels-last memory format"))
    balance_by: list[str] = field(default_factory=lambda: ["robot"], metadata=option(
        "comma-separated catalog columns to sample evenly over"))
    val_every: int = 200
    val_batches: int = 4
    checkpoint_every: int = 200
    gif_every: int = 500
    num_workers: int = field(default=0, metadata=option("data loader worker processes", flag="workers"))
    cache: bool = field(default=False, metadata=option("build/use the decoded-frame cache"))
    budget_minutes: float | None = field(default=None, metadata=option(
        "stop after this much training time (the schedules are stretched over it); --steps is then an upper bound",
        flag="minutes"))
    seed: int = 0

    def __post_init__(self) -> None:
        if self.loss not in LOSS_NAMES:
            raise ConfigError(f"loss must be one of {list(LOSS_NAMES)}, got {self.loss!r}")
        weights = {name: getattr(self, name)
                   for name in ("track_weight", "object_track_weight", "moved_track_weight", "gate_weight",
                                "state_weight")}
        negative = [f"{name}={w:g}" for name, w in weights.items() if w < 0]
        if negative:
            raise ConfigError(f"track, gate and state weights must be >= 0, got {', '.join(negative)}")
        if self.gate_lr is not None and self.gate_lr <= 0:
            raise ConfigError(f"gate_lr must be positive, got {self.gate_lr:g}")
        if self.gate_weight > 0 and self.track_weight == 0:
            raise ConfigError("gate_weight needs track_weight > 0: the gate moves the maps the track loss scores")
        if self.steps < 1 or self.batch_size < 1:
            raise ConfigError("steps and batch_size must be positive")
        self.img_size = tuple(self.img_size)  # type: ignore[assignment]
        self.balance_by = list(self.balance_by)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> TrainConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in known})
