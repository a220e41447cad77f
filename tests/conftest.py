from __future__ import annotations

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
