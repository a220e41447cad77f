"""The base of every error this package raises on purpose, importable without the format's
dependencies (h5py, PyAV), so that models, simulation and control need not load them."""

from __future__ import annotations

from collections.abc import Mapping


class RoboNetError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(RoboNetError, ValueError):
    """A setting (a flag, a config field, a size) is malformed or out of range."""


def require_positive(values: Mapping[str, float]) -> None:
    """Raise a :class:`ConfigError` naming every one of ``values`` (label: value) that is not
    above zero, nan included."""
    bad = [f"{label} {value}" for label, value in values.items() if not value > 0]
    if bad:
        raise ConfigError(f"{', '.join(bad)}: must be positive")
