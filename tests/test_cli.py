"""The ``robonet`` command, run as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from PIL import Image


def robonet(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robonet.cli", *map(str, args)],
                          capture_output=True, text=True, check=False)


def test_info_json_and_text(samples):
    fetch = next(p for p in samples if "fetch" in p.name)
    out = robonet("info", fetch, "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["metadata"]["robot"] == "fetch"
    assert info["cameras"][0] == {"cam": 0, "shape": [112, 112, 3], "T": 15, "image_format": "BGR"}
    assert info["arrays"]["policy/actions"] == {"shape": [14, 2], "dtype": "float32"}
    text = robonet("info", fetch).stdout
    assert "cam0: 15 frames 112x112 BGR" in text and "Random Pushing Policy" in text


def test_catalog_query_tag(sample_copy):
    out = robonet("catalog", sample_copy, "--quiet")
    assert out.returncode == 0, out.stderr
    assert "6 trajectories" in out.stdout and "sawyer" in out.stdout
    assert robonet("tag", sample_copy, "--where", "robot == 'fetch'", "--set", "lab=stanford").returncode == 0
    found = robonet("query", sample_copy, "lab == 'stanford' or ncam == 5").stdout.split()
    assert sorted(p.rsplit("/", 1)[1] for p in found) == ["berkeley_sawyer_cornoise_traj1.hdf5",
                                                          "stanford_fetch_traj464.hdf5"]


def test_view_writes_gif_mp4_png(samples, tmp_path):
    widowx = next(p for p in samples if "widowx" in p.name)
    for suffix in ("gif", "mp4", "png"):
        out = robonet("view", widowx, "--cam", 2, "--out", tmp_path / f"v.{suffix}")
        assert out.returncode == 0, out.stderr
    with Image.open(tmp_path / "v.gif") as gif:
        assert gif.n_frames == 31 and gif.size == (320, 240)
    strip = np.asarray(Image.open(tmp_path / "v.png"))
    assert strip.shape == (240, 3200, 3)
    assert (tmp_path / "v.mp4").read_bytes()[4:8] == b"ftyp"


def test_bad_file_gives_one_clear_line(tmp_path):
    bad = tmp_path / "junk.hdf5"
    bad.write_bytes(b"not hdf5 at all")
    out = robonet("info", bad)
    assert out.returncode == 2
    assert out.stderr.strip().startswith(f"robonet info: error: {bad}: not a readable HDF5 file")


def test_cache_build(sample_copy):
    out = robonet("cache", "build", sample_copy, "--img-size", "24x32", "--where", "robot != 'fetch'", "--quiet")
    assert out.returncode == 0, out.stderr
    assert "cached 18 camera streams of 5 trajectories at 24x32" in out.stdout
    frames = np.load(sample_copy / ".robonet" / "cache-24x32" / "frames.npy", mmap_mode="r")
    assert frames.shape == (18 * 31, 24, 32, 3)


def test_a_plain_script_without_a_main_guard_can_use_worker_processes(tmp_path):
    """A README example pasted into a file: the catalog's process pool must not re-run it."""
    script = tmp_path / "example.py"
    script.write_text(
        "from robonet.catalog import Catalog\n"
        "from robonet.synthetic import SyntheticConfig, write_dataset\n"
        f"write_dataset({str(tmp_path / 'data')!r}, 20, config=SyntheticConfig(T=4, height=24, width=32), "
        "progress=False)\n"
        f"print('rows', len(Catalog.build({str(tmp_path / 'data')!r}, workers=2, progress=False)))\n"
    )
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.count("rows 20") == 1, run.stdout


def test_wrong_paths_get_one_line_and_leave_nothing_behind(tmp_path, samples, sample_copy):
    empty = tmp_path / "empty"
    empty.mkdir()
    missing = tmp_path / "mistyped"
    cases = {
        ("catalog", missing): "mistyped: no such folder",
        ("catalog", empty): "empty: no trajectory files",
        ("query", missing, "robot == 'sawyer'"): "mistyped: no such folder",
        ("catalog", samples[0]): "not a folder",
        ("check", missing / "x.hdf5"): "x.hdf5: no such file",
        ("check", empty): "a folder, not a trajectory file",
        ("train", "--data", empty, "--steps", "1", "--out", tmp_path / "run"): "empty: no readable trajectory files",
        ("train", "--data", sample_copy, "--steps", "0", "--out", tmp_path / "run"): "steps and batch_size must be",
        ("query", sample_copy, "robot =="): "cannot evaluate query 'robot =='",
        ("view", samples[0], "--cam", "7", "--out", tmp_path / "x.gif"): "camera 7 out of range (file has 5)",
        ("view", samples[0], "--out", tmp_path / "x.webm"): "unknown output type '.webm'",
    }
    for args, message in cases.items():
        out = robonet(*args)
        assert out.returncode == 2 and message in out.stderr, (args, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr, (args, out.stderr)
    assert list(empty.iterdir()) == [] and not missing.exists()  # no .robonet/ in a folder that was wrong


def test_malformed_sizes_are_usage_errors(tmp_path):
    for args in (("train", "--img-size", "48x"), ("cache", "build", tmp_path, "--img-size", "0x64"),
                 ("collect", "--img-size", "big")):
        out = robonet(*args)
        assert out.returncode == 2 and "a frame size is HxW such as 48x64" in out.stderr, (args, out.stderr)
        assert "Traceback" not in out.stderr


def test_help_shows_the_defaults():
    out = robonet("train", "--help").stdout
    assert "default: 2000" in out and "(default: auto)" in out and "default: None" not in out
    assert "(default: 96x128)" in robonet("collect", "--help").stdout


def test_a_closed_pipe_ends_quietly(samples):
    process = subprocess.Popen([sys.executable, "-m", "robonet.cli", "info", *map(str, samples)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # as `| head -0` does, before the command has written anything
    stderr = process.stderr.read().decode()
    assert process.wait() == 141 and stderr == "", stderr


def test_models_import_without_the_file_format():
    code = "import sys, robonet.models; print(sorted({'h5py', 'av', 'fsspec'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_version_and_the_top_level_catalog():
    import robonet as package
    from robonet.catalog import Catalog

    out = robonet("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"robonet {package.__version__}"
    assert package.Catalog is Catalog and "Catalog" in package.__all__


def test_building_the_command_line_loads_neither_torch_nor_mujoco():
    """Every option comes from a config's fields; the configs import no torch or MuJoCo, so
    `robonet --help` and a user's typo answer at once."""
    code = ("import sys; from robonet.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('torch', 'mujoco') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_a_gif_keeps_the_colours_of_markers_drawn_on_real_frames(samples, tmp_path):
    """A planner's GIF marks the goal and the designated pixel with a few pixels of pure colour
    on a camera frame of many shades; the GIF's palette must keep them (PIL's default median
    cut turned them grey)."""
    from robonet.format.hdf5 import TrajectoryFile
    from robonet.media import draw_points, save_gif

    widowx = next(p for p in samples if "widowx" in p.name)
    with TrajectoryFile(widowx) as f:
        frames = np.asarray(f.frames(2))[:4]
    marks = {(40, 220, 40): (60, 80), (40, 120, 255): (120, 200), (255, 220, 0): (200, 40)}
    drawn = frames
    for colour, point in marks.items():
        drawn = np.stack([draw_points(frame, np.array([point], float), colour, radius=2) for frame in drawn])
    path = save_gif(drawn, tmp_path / "marked.gif")
    with Image.open(path) as gif:
        for i in range(gif.n_frames):
            gif.seek(i)
            rgb = np.asarray(gif.convert("RGB"))
            for colour, (r, c) in marks.items():
                assert tuple(rgb[r, c]) == colour, (i, colour, rgb[r, c])
