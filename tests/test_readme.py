"""The README's Python examples run as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_examples_run(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    # The examples write under /tmp; here under the test's own folder, so that a user who
    # runs them after `make test` finds no leftovers (a finished run would "resume").
    text = (ROOT / "README.md").read_text().replace('"/tmp/', f'"{tmp_path}/')
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    # Each block on its own, as a user pastes one into a fresh script: none may lean on
    # names an earlier block defined.
    namespaces = []
    for block in blocks:
        namespaces.append({"__name__": "__main__"})
        exec(compile(block, "README.md", "exec"), namespaces[-1])  # noqa: S102 - the README is ours
    batch = next(ns["batch"] for ns in namespaces if "batch" in ns)
    assert batch["images"].shape[1:] == (15, 1, 3, 48, 64)
    tagged = next(ns["sawyers"] for ns in namespaces if "sawyers" in ns)
    assert set(tagged.frame["robot"]) == {"sawyer"} and set(tagged.frame["lab"]) == {"berkeley"}
    assert os.path.exists(tmp_path / "kuka_exact.hdf5")


def test_the_layout_map_names_files_that_exist():
    text = (ROOT / "README.md").read_text()
    table = text.split("Where things happen:", 1)[1].split("\n\n", 2)[1]
    named = re.findall(r"`([\w/]+\.py)`", table)
    assert len(named) >= 15
    missing = [name for name in named if not (ROOT / "src" / "robonet" / name).is_file()]
    assert not missing, missing
