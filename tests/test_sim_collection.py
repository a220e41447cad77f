"""Collecting simulated datasets: files the catalog reads, resuming, determinism, the CLI."""

from __future__ import annotations

import importlib.util
import os
import shutil

import numpy as np
import pytest

pytest.importorskip("robonet.sim.env")  # sets MUJOCO_GL before MuJoCo loads
if importlib.util.find_spec("robosuite") is None:  # its model files, not its code
    pytest.skip("needs: pip install --no-deps robosuite==1.5.2", allow_module_level=True)

import robonet  # noqa: E402
from robonet.catalog import Catalog  # noqa: E402
from robonet.cli import main  # noqa: E402
from robonet.format import MANDATORY_METADATA  # noqa: E402
from robonet.sim import collect_dataset  # noqa: E402

FILLED = (*MANDATORY_METADATA, "environment_size", "term_t", "low_bound", "high_bound",
          "traj_ok")


@pytest.fixture(scope="module")
def small_lab(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab")
    paths = collect_dataset(out, robots=["panda", "widowx"], n_per_robot=2, seed=3, cams=2,
                            steps=10)
    return out, paths


def test_collection_is_read_by_the_catalog_with_every_column_filled(small_lab):
    out, paths = small_lab
    assert len(paths) == 4 and all(os.path.exists(p) for p in paths)
    frame = Catalog.build(out, workers=1, progress=False, persist=False).frame
    assert len(frame) == 4
    assert sorted(frame["robot"].unique()) == ["panda", "widowx"]
    for column in FILLED:
        assert column in frame.columns, column
        assert frame[column].notna().all(), column
    assert (frame["ncam"] == 2).all()
    traj = robonet.read(paths[0])
    assert traj.images[0].shape == (11, 96, 128, 3)
    assert traj.misc["traj_ok"]


def test_rerun_resumes_without_rewriting(small_lab):
    out, paths = small_lab
    before = {p: os.stat(p).st_mtime_ns for p in paths}
    os.remove(paths[1])
    again = collect_dataset(out, robots=["panda", "widowx"], n_per_robot=2, seed=3, cams=2,
                            steps=10)
    assert again == paths
    assert all(os.stat(p).st_mtime_ns == before[p] for p in paths if p != paths[1])
    assert os.path.exists(paths[1])


def test_rerun_with_other_settings_is_refused(small_lab, tmp_path, capsys):
    """Files made at another size used to be skipped as done and reported collected."""
    from robonet.cli import main
    from robonet.errors import RoboNetError
    from robonet.sim.collection import SETTINGS_FILE

    out, paths = small_lab
    with pytest.raises(RoboNetError, match=r"image_size=\[96, 128\] \(now \[48, 64\]\)"):
        collect_dataset(out, robots=["panda", "widowx"], n_per_robot=2, seed=3, cams=2, steps=10,
                        image_size=(48, 64))
    assert main(["collect", "--out", str(out), "--robots", "panda", "--n", "2", "--seed", "4", "--steps", "10",
                 "--cams", "2"]) == 2
    assert "collected with other settings: seed=3 (now 4)" in capsys.readouterr().err
    # More trajectories with the same settings extend it; a folder from before settings were
    # recorded is checked by its files' frame size.
    more = collect_dataset(out, robots=["panda", "widowx"], n_per_robot=3, seed=3, cams=2, steps=10)
    assert more[:2] == paths[:2] and len(more) == 6
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    shutil.copyfile(paths[0], legacy / os.path.basename(paths[0]))
    with pytest.raises(RoboNetError, match="holds 96x128 frames"):
        collect_dataset(legacy, robots=["panda"], n_per_robot=2, seed=3, cams=2, steps=10, image_size=(48, 64))
    assert not (legacy / SETTINGS_FILE).exists()


def test_same_seed_same_files_whatever_the_worker_count(small_lab, tmp_path):
    _, paths = small_lab
    fresh = collect_dataset(tmp_path, robots=["panda", "widowx"], n_per_robot=2, seed=3,
                            cams=2, steps=10, workers=2)
    for a, b in zip(paths, fresh, strict=True):
        ta, tb = robonet.read(a), robonet.read(b)
        np.testing.assert_array_equal(ta.states, tb.states)
        np.testing.assert_array_equal(ta.actions, tb.actions)
        np.testing.assert_array_equal(ta.images[1], tb.images[1])
        np.testing.assert_array_equal(ta.extra["env/bbox_annotations"],
                                      tb.extra["env/bbox_annotations"])


def test_cli_collects_with_a_progress_bar(tmp_path, capsys):
    code = main(["collect", "--robots", "sawyer", "--n", "2", "--steps", "5", "--cams", "1-3",
                 "--img-size", "48x64", "--out", str(tmp_path), "--seed", "1",
                 "--noise", "correlated", "--no-autograsp", "--flip-p", "0.15"])
    assert code == 0
    captured = capsys.readouterr()
    assert "2 trajectories" in captured.out and "collect" in captured.err
    files = sorted(tmp_path.glob("sim_sawyer_traj*.hdf5"))
    assert len(files) == 2
    traj = robonet.read(files[0])
    assert traj.images[0].shape[1:] == (48, 64, 3)
    assert 1 <= traj.ncam <= 3
    assert traj.actions.shape == (5, 5) and traj.metadata["primitives"] == "none"
    assert traj.metadata["policy_desc"].startswith("correlated(")
