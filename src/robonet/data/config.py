"""What a training loader delivers, as one dataclass."""

from __future__ import annotations

from dataclasses import dataclass

from robonet.errors import ConfigError


@dataclass
class LoaderConfig:
    """Clip, image and array settings of :class:`~robonet.data.RoboNetDataset`.

    Defaults follow the original RoboNet loader: 48x64 images, 4-D actions, 5-D states.
    ``cams=None`` picks one random camera per sample, as the original did; a list loads
    those cameras in that order. Zero padding is allowed by default, truncation is not
    (it drops information, so it must be asked for). ``tracks`` adds the tool's and the
    objects' pixel tracks where files carry them (:mod:`robonet.data.tracks`);
    ``tool_points`` the commanded tool's footprint at every frame
    (:func:`~robonet.data.tracks.tool_footprints`), zeros where files lack calibration.
    """

    load_T: int = 15
    img_size: tuple[int, int] = (48, 64)
    cams: list[int] | None = None
    target_adim: int = 4
    target_sdim: int = 5
    pad_actions: bool = True
    truncate_actions: bool = False
    pad_states: bool = True
    truncate_states: bool = False
    impute_autograsp: bool = True
    normalize: bool = False
    color_augment: float = 0.0
    image_dtype: str = "uint8"
    tracks: bool = False
    tool_points: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        if self.load_T < 1:
            raise ConfigError(f"load_T must be >= 1, got {self.load_T}")
        if self.image_dtype not in ("uint8", "float32"):
            raise ConfigError(f"image_dtype must be 'uint8' or 'float32', got {self.image_dtype!r}")
        self.img_size = tuple(int(s) for s in self.img_size)  # type: ignore[assignment]


