"""SIGKILL in the middle of `robonet collect`, `robonet catalog` and `robonet cache build`,
then the same command again: no half-written file is ever read as good, and the rerun
completes what was missing and clears what the killed run left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import robonet
from robonet.catalog import Catalog
from robonet.data.cache import FrameCache, default_cache_dir
from robonet.synthetic import write_dataset


def _robonet(*args: str) -> list[str]:
    return [sys.executable, "-m", "robonet.cli", *args]


def _kill_when(cmd: list[str], ready: Callable[[], bool], timeout: float = 120) -> None:
    """Start ``cmd`` and SIGKILL it as soon as ``ready()`` holds (fail if it ends first)."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, start_new_session=True)
    deadline = time.monotonic() + timeout
    try:
        while not ready():
            assert proc.poll() is None, f"finished before it could be killed: {proc.stderr.read().decode()[-500:]}"
            assert time.monotonic() < deadline, "never got to the point of killing"
            time.sleep(0.005)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the command and any workers it started
        proc.wait()


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and p.name != ".robonet")


@pytest.mark.slow
def test_collect_killed_then_rerun(tmp_path: Path) -> None:
    out = tmp_path / "lab"
    args = ("collect", "--out", str(out), "--robots", "panda", "--n", "6", "--steps", "10")

    def writing() -> bool:  # a trajectory half-written, or at least one done
        return out.exists() and (bool(_hidden(out)) or len(list(out.glob("*.hdf5"))) >= 2)

    _kill_when(_robonet(*args), writing)
    for path in out.glob("*.hdf5"):
        robonet.read(path)  # whatever is named *.hdf5 is whole
    subprocess.run(_robonet(*args), check=True, capture_output=True)
    assert len([robonet.read(p) for p in out.glob("*.hdf5")]) == 6
    assert _hidden(out) == []


@pytest.mark.slow
def test_catalog_killed_then_rerun(tmp_path: Path) -> None:
    data = tmp_path / "data"
    write_dataset(data, 150, progress=False)
    _kill_when(_robonet("catalog", str(data), "--workers", "1", "--quiet"), lambda: True)
    try:
        partial = Catalog.load(data)
    except FileNotFoundError:
        partial = None
    assert partial is None or len(partial) <= 150
    subprocess.run(_robonet("catalog", str(data), "--quiet"), check=True, capture_output=True)
    cat = Catalog.load(data)
    assert len(cat) == 150 and len(cat.bad) == 0


@pytest.mark.slow
def test_cache_build_killed_then_rerun(tmp_path: Path) -> None:
    data = tmp_path / "data"
    write_dataset(data, 60, progress=False)
    cat = Catalog.build(data, progress=False)
    target = default_cache_dir(str(data), (48, 64))

    def filling() -> bool:  # the build's private folder exists and its frames are being written
        return any((p / "frames.npy").exists() for p in target.parent.glob(f".{target.name}.*"))

    _kill_when(_robonet("cache", "build", str(data), "--workers", "1", "--quiet"), filling)
    assert not target.exists()  # never a half-built cache under the real name
    assert list(target.parent.glob(f".{target.name}.*"))  # what the killed build left
    subprocess.run(_robonet("cache", "build", str(data), "--quiet"), check=True, capture_output=True)
    cache = FrameCache(target)
    assert all((sha, 0) in cache for sha in cat["sha256"]) and len(cat) == 60
    assert list(target.parent.glob(f".{target.name}.*")) == []
