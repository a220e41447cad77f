"""Everything a training run needs to know, as one dataclass that checkpoints carry."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from robonet.errors import ConfigError
from robonet.models.losses import LOSSES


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
    ``object_track_weight`` weighs the objects' points against the tool's.
    """

    data: str = ""
    out: str = "runs/video"
    model: str = "base"
    where: str | None = None
    load_T: int = 15
    img_size: tuple[int, int] = (48, 64)
    target_adim: int = 4
    target_sdim: int = 5
    use_state: bool = False
    batch_size: int = 16
    steps: int = 2000
    lr: float = 1e-3
    grad_clip: float = 1.0
    loss: str = "l1"
    track_weight: float = 0.0
    object_track_weight: float = 1.0
    schedule_k: float = 900.0
    precision: str = "auto"
    channels_last: bool = True
    balance_by: list[str] = field(default_factory=lambda: ["robot"])
    val_every: int = 200
    val_batches: int = 4
    checkpoint_every: int = 200
    gif_every: int = 500
    num_workers: int = 0
    cache: bool = False
    budget_minutes: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if self.loss not in LOSSES:
            raise ConfigError(f"loss must be one of {sorted(LOSSES)}, got {self.loss!r}")
        if self.track_weight < 0 or self.object_track_weight < 0:
            raise ConfigError(f"track weights must be >= 0, got {self.track_weight}, {self.object_track_weight}")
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
