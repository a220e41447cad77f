"""Progress bars for people and for logs.

On a terminal this is tqdm. Written to a file or a pipe (a ``make demo`` log, CI), tqdm's
carriage-return redraws pile up into thousands of updates; there each refresh is a line of
its own, at most every 30 s and every 5 % of the total.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any

from tqdm import tqdm

LOG_INTERVAL_S = 30.0


class _LogLines(tqdm):
    def set_postfix(self, ordered_dict: Any = None, refresh: bool = True, **kwargs: Any) -> None:
        # Shown with the next periodic line, not as a line of its own at every step.
        super().set_postfix(ordered_dict, refresh=False, **kwargs)

    def set_description(self, desc: str | None = None, refresh: bool = True) -> None:
        super().set_description(desc, refresh=False)

    @staticmethod
    def status_printer(file):  # noqa: ANN001, ANN205 - tqdm's own hook
        def print_status(s: str) -> None:
            if s.strip():
                file.write(s.strip() + "\n")
                file.flush()
        return print_status


def _is_terminal(file: Any) -> bool:
    try:
        return bool(file.isatty())
    except (AttributeError, ValueError):
        return False


def progress_bar(iterable: Iterable | None = None, **kwargs: Any) -> tqdm:
    """``tqdm(iterable, **kwargs)`` that degrades to plain lines without a terminal."""
    file = kwargs.get("file") or sys.stderr
    if kwargs.get("disable") or _is_terminal(file):
        return tqdm(iterable, **kwargs)
    total = kwargs.get("total")
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)  # type: ignore[arg-type]
    kwargs.setdefault("mininterval", LOG_INTERVAL_S)
    kwargs.setdefault("ascii", True)
    if total:
        kwargs.setdefault("miniters", max(1, int(total) // 20))
    return _LogLines(iterable, **kwargs)
