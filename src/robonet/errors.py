"""The base of every error this package raises on purpose, importable without the format's
dependencies (h5py, PyAV), so that models, simulation and control need not load them."""

from __future__ import annotations


class RoboNetError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(RoboNetError, ValueError):
    """A setting (a flag, a config field, a size) is malformed or out of range."""
