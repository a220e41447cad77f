"""Frame sizes written as HxW (``48x64``): one parser for every flag and config that takes one."""

from __future__ import annotations

import argparse

from robonet.errors import ConfigError


def parse_size(text: str) -> tuple[int, int]:
    """'48x64' -> (48, 64): height x width, both positive."""
    h, sep, w = text.strip().lower().partition("x")
    if not sep or not h.isdigit() or not w.isdigit() or int(h) < 1 or int(w) < 1:
        raise ConfigError(f"a frame size is HxW such as 48x64, got {text!r}")
    return int(h), int(w)


def size_arg(text: str) -> tuple[int, int]:
    """``parse_size`` as an argparse ``type``: a malformed size is one usage line."""
    try:
        return parse_size(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
