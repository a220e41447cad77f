"""The simulated lab's robots and scene kinds by name, importable without MuJoCo (the command
line and the demo list them before anything is simulated; tests check them against the registry)."""

from __future__ import annotations

from robonet.flags import known_names

ROBOT_NAMES = ("sawyer", "panda", "kuka", "baxter", "ur5e", "widowx")
SCENES = ("random", "plain")  # robonet.sim.randomize.scene_randomization


def robot_list(text: str) -> tuple[str, ...]:
    """``"sawyer,panda"`` (or ``"all"``) -> the robots' names: an argparse ``type`` that names
    the unknown ones."""
    if text.strip() == "all":
        return ROBOT_NAMES
    return known_names(text, ROBOT_NAMES, "robot", f"known: {', '.join(ROBOT_NAMES)}, or all")
