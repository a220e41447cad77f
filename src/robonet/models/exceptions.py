"""Errors raised by the video-prediction models."""

from __future__ import annotations

from robonet.errors import RoboNetError


class ModelError(RoboNetError):
    """A model was asked for something it cannot do: an unknown config, mismatched shapes."""
