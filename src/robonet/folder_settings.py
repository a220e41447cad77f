"""A collection folder's record of the settings its files were made with.

A collection resumes by skipping the files it finds; resumed with other settings it would mix
two collections and report them as one. Every collector keeps its settings in one JSON file in
the folder and checks them here before it makes anything.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from robonet.atomic import atomic_path
from robonet.errors import ConfigError

_MAX_BYTES = 1 << 20  # a settings file is a few hundred bytes: a larger one is not ours


def check_folder_settings(recorded: str | Path, now: dict[str, Any], record: bool = True) -> None:
    """Refuse, in one line naming the folder, the settings that differ and ``recorded``, to
    resume a folder whose ``recorded`` settings are not ``now`` (plain JSON values); where the
    folder has none, write ``now`` there atomically if ``record`` (a caller passes False for a
    folder of files made before settings were recorded, which resumes as it did)."""
    recorded = Path(recorded)
    if not recorded.exists():
        if record:
            with atomic_path(recorded, ".json") as tmp:
                Path(tmp).write_text(json.dumps(now, indent=1) + "\n")
        return
    try:
        if recorded.stat().st_size > _MAX_BYTES:
            raise ValueError(f"over {_MAX_BYTES} bytes")
        before = json.loads(recorded.read_text())
        if not isinstance(before, dict):
            raise ValueError("no settings in it")
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{recorded}: not a readable settings file ({exc})") from None
    changed = [k for k in now if before.get(k) != now[k]]
    if changed:
        details = "; ".join(f"{k}={before.get(k)} (now {now[k]})"[:160] for k in changed)
        raise ConfigError(f"{recorded.parent}: collected with other settings: {details} ({', '.join(changed)} "
                          f"differ: {recorded}); collect into another folder")
