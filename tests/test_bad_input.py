"""Bad files: each gives an error naming the file and the problem; catalogs keep the good rows."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import robonet
from robonet.catalog import Catalog
from robonet.hub.hostile import ATTACKS, hostile_bytes


def _truncated(folder):
    path = folder / "truncated.hdf5"
    data = (folder / "berkeley_widowx_traj169.hdf5").read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path, "not a readable HDF5 file"


def _random_bytes(folder):
    path = folder / "random.hdf5"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    return path, "not a readable HDF5 file"


def _copy_of(folder, name, source="penn_kuka_traj519.hdf5"):
    path = folder / name
    path.write_bytes((folder / source).read_bytes())
    return path


def _missing_state(folder):
    path = _copy_of(folder, "no_state.hdf5")
    with h5py.File(path, "r+") as h5:
        del h5["env/state"]
    return path, "missing dataset env/state"


def _garbage_mp4(folder):
    path = _copy_of(folder, "garbage_mp4.hdf5")
    with h5py.File(path, "r+") as h5:
        video = h5["env/cam2_video/frames"]
        video[...] = np.random.default_rng(1).integers(0, 256, video.shape, dtype=np.uint8)
    return path, "camera 2: MP4 stream cannot be"


def _wrong_T(folder):
    path = _copy_of(folder, "wrong_T.hdf5")
    with h5py.File(path, "r+") as h5:
        h5["env/cam1_video/frames"].attrs["T"] = 20
    return path, "camera 1: attribute T=20 but env/state has 31 steps"


def _attack(name):
    """A reader attack of ``robonet.hub.hostile`` on a real sample."""
    def breaker(folder):
        path = folder / f"{name}.hdf5"
        path.write_bytes(hostile_bytes(name, (folder / "stanford_fetch_traj464.hdf5").read_bytes()))
        return path, ATTACKS[name].problem
    breaker.__name__ = name
    return breaker


HOSTILE = [_attack(name) for name, attack in ATTACKS.items() if attack.stopped_by == "read"]
BREAKERS = [_truncated, _random_bytes, _missing_state, _garbage_mp4, _wrong_T, *HOSTILE]


@pytest.mark.parametrize("breaker", BREAKERS, ids=lambda b: b.__name__.strip("_"))
def test_read_names_file_and_problem(sample_copy, breaker):
    path, problem = breaker(sample_copy)
    with pytest.raises(robonet.FormatError) as info:
        robonet.read(path)
    assert str(path) in str(info.value)
    assert problem in str(info.value)


def test_catalog_lists_bad_files_and_keeps_good_rows(sample_copy):
    expected = dict(breaker(sample_copy) for breaker in BREAKERS)
    cat = Catalog.build(sample_copy, progress=False)
    assert len(cat) == 6
    assert sorted(cat.index) == sorted(p.name for p in sample_copy.glob("*_traj*.hdf5"))
    assert len(cat.bad) == len(expected)
    for path, problem in expected.items():
        reason = cat.bad.loc[path.name, "reason"]
        assert problem in reason, reason
        assert cat.bad.loc[path.name, "path"] == str(path)
    # Unchanged bad files are remembered, not re-read, and still reported.
    again = Catalog.build(sample_copy, progress=False)
    assert again.stats.read == 0 and len(again.bad) == len(expected)


def test_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(robonet.FormatError, match="no such file"):
        robonet.read(tmp_path / "nope.hdf5")


def test_hostile_files_fail_fast_without_allocating(sample_copy):
    """Each file is small; reading, cataloging and checking all of them in a fresh process
    stays far below the gigabytes they declare."""
    import subprocess
    import sys

    paths = [breaker(sample_copy)[0] for breaker in HOSTILE]
    assert max(p.stat().st_size for p in paths) < 1e6
    # Peak memory is measured above a baseline taken after imports and one honest read and
    # check, so that the figure is what the hostile files cost and not what torch costs.
    script = (
        "import resource, sys, robonet\n"
        "from robonet.hub.checks import check_file\n"
        "def peak():\n"
        "    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024\n"
        "robonet.read(sys.argv[1])\n"
        "check_file(sys.argv[1])\n"
        "print(peak())\n"
        "for path in sys.argv[2:]:\n"
        "    try:\n"
        "        robonet.read(path)\n"
        "    except robonet.FormatError:\n"
        "        pass\n"
        "    else:\n"
        "        raise SystemExit(f'{path} was read')\n"
        "    assert not check_file(path).passed\n"
        "    print(peak())\n"
    )
    honest = next(p for p in sorted(sample_copy.glob("*.hdf5")) if p not in paths)
    cmd = [sys.executable, "-c", script, str(honest), *map(str, paths)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    base, *peaks = map(int, out.stdout.split())
    grew = {p.name: peak - base for p, peak in zip(paths, peaks, strict=True) if peak - base >= 200}
    assert not grew, f"MB above the {base} MB baseline: {grew}"  # the files declare GBs
    cat = Catalog.build(sample_copy, progress=False)
    assert {p.name for p in paths} <= set(cat.bad.index)
