"""The simulated lab's robots by name, importable without MuJoCo (the command line and the
demo list them before anything is simulated; tests check them against the registry)."""

from __future__ import annotations

import argparse

from robonet.flags import comma_list

ROBOT_NAMES = ("sawyer", "panda", "kuka", "baxter", "ur5e", "widowx")


def robot_list(text: str) -> tuple[str, ...]:
    """``"sawyer,panda"`` (or ``"all"``) -> the robots' names: an argparse ``type`` that names
    the unknown ones."""
    if text.strip() == "all":
        return ROBOT_NAMES
    names = tuple(comma_list(text))
    unknown = [name for name in names if name not in ROBOT_NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown robot {', '.join(unknown) or repr(text)} "
                                         f"(known: {', '.join(ROBOT_NAMES)}, or all)")
    return names
