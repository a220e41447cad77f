"""Errors of the hub: each maps to one HTTP status in the service."""

from __future__ import annotations

from robonet.errors import RoboNetError


class HubError(RoboNetError):
    """Base class of the hub's own errors."""

    status = 400


class Unauthorized(HubError):
    """No contributor token, or one the hub did not issue."""

    status = 401


class BadForm(HubError):
    """A multipart upload the hub cannot take apart (no boundary, truncated, too many parts)."""


class RequestTimeout(HubError):
    """The client stopped sending its request."""

    status = 408


class TooLarge(HubError):
    """The upload is over the hub's size limit."""

    status = 413


class UploadFailed(HubError):
    """The client gave up on a file after its retries."""
