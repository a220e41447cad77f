from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1] / ".." / "shared" / "robonet-samples"
SAMPLE_FILES = sorted(SAMPLES.glob("*.hdf5"))


@pytest.fixture(scope="session")
def samples() -> list[Path]:
    if not SAMPLE_FILES:
        pytest.fail(f"real RoboNet samples not found in {SAMPLES}")
    return SAMPLE_FILES


@pytest.fixture
def sample_copy(tmp_path: Path, samples: list[Path]) -> Path:
    """A writable copy of the sample folder."""
    out = tmp_path / "samples"
    out.mkdir()
    for path in samples:
        shutil.copyfile(path, out / path.name)
    return out


@pytest.fixture(scope="session", autouse=True)
def _one_share_of_the_cores_per_worker() -> None:
    """Under pytest-xdist every worker would otherwise start as many torch threads as the
    machine has cores; on 2 cores two workers then fight, and the training tests ran 2.5x
    slower than alone (CI went past 10 minutes)."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers > 1:
        try:
            import torch
        except ImportError:
            return
        torch.set_num_threads(max(1, (os.cpu_count() or 1) // workers))
