"""Reading real RoboNet files and every variant of the format."""

from __future__ import annotations

import io

import av
import h5py
import numpy as np
import pytest

import robonet
from robonet.format.video import decode_mp4

# The table of ../shared/robonet-samples/README.md.
EXPECTED = {
    "berkeley_sawyer_cornoise_traj1.hdf5": ("sawyer", "sawyer-2Finger", "vestri_table_correlated", 5, (31, 240, 320, 3), "RGB", (31, 5), (30, 4)),  # noqa: E501
    "berkeley_widowx_traj169.hdf5": ("widowx", "widowx", "widowx2", 3, (31, 240, 320, 3), "RGB", (31, 5), (30, 4)),
    "penn_baxter_left_traj917.hdf5": ("baxter", "baxter_gripper", "3_View", 3, (31, 240, 320, 3), "RGB", (31, 5), (30, 4)),  # noqa: E501
    "penn_kuka_traj519.hdf5": ("kuka", "kuka_gripper", "4_View", 4, (31, 240, 320, 3), "RGB", (31, 5), (30, 4)),
    "stanford_fetch_traj464.hdf5": ("fetch", "fetch", "fetch", 1, (15, 112, 112, 3), "BGR", (15, 3), (14, 2)),
    "stanford_franka_traj3389.hdf5": ("franka", "hand", "multiview_3", 3, (31, 240, 320, 3), "RGB", (31, 5), (30, 4)),
}


def test_every_sample_matches_the_readme_table(samples):
    assert sorted(p.name for p in samples) == sorted(EXPECTED)
    for path in samples:
        robot, gripper, config, ncam, frames, fmt, state, actions = EXPECTED[path.name]
        traj = robonet.read(path)
        assert traj.metadata["robot"] == robot
        assert traj.metadata["gripper"] == gripper
        assert traj.metadata["camera_configuration"] == config
        assert traj.ncam == ncam
        for cam in range(ncam):
            assert traj.frames(cam).shape == frames
            assert traj.frames(cam).dtype == np.uint8
        assert traj.states.shape == state
        assert traj.actions.shape == actions
        with robonet.open(path) as f:
            assert f.image_format(0) == fmt
            assert f.file_version == "0.1.0"


def test_object_classes_stored_as_bytes_come_back_as_str(samples):
    franka = next(p for p in samples if "franka" in p.name)
    with h5py.File(franka) as h5:
        assert h5["metadata"].attrs["object_classes"].dtype.kind == "S"  # the quirk is real
    assert robonet.read(franka).metadata["object_classes"] == ["toys"]


def test_bgr_fetch_comes_back_rgb(samples):
    fetch = next(p for p in samples if "fetch" in p.name)
    rgb = robonet.read(fetch).frames(0).astype(int)
    with h5py.File(fetch) as h5:
        stored = decode_mp4(h5["env/cam0_video/frames"][()]).astype(int)
    np.testing.assert_array_equal(rgb, stored[..., ::-1])
    # The scene holds a red toy on a wooden arena: in RGB order, strongly red pixels are many
    # and strongly blue ones few; the stored (BGR) order says the opposite.
    def red(x):
        return int(((x[..., 0] > 150) & (x[..., 1] < 90) & (x[..., 2] < 90)).sum())

    def blue(x):
        return int(((x[..., 2] > 150) & (x[..., 1] < 90) & (x[..., 0] < 90)).sum())

    assert red(rgb) > 20 * max(blue(rgb), 1)
    assert rgb[..., 0].mean() > rgb[..., 2].mean() + 10


def test_lazy_window_equals_full_decode(samples):
    sawyer = samples[0]
    full = robonet.read(sawyer).frames(1)
    with robonet.open(sawyer) as f:
        clip = f.frames(1, start=5, stop=20)
        assert f.T == 31 and f.ncam == 5
    np.testing.assert_array_equal(clip, full[5:20])


def test_lazy_read_never_touches_other_cameras(sample_copy):
    path = sample_copy / "berkeley_sawyer_cornoise_traj1.hdf5"
    with h5py.File(path, "r+") as h5:
        data = h5["env/cam0_video/frames"]
        data[...] = np.random.default_rng(0).integers(0, 256, data.shape, dtype=np.uint8)
    with robonet.open(path) as f:
        assert f.frames(2, 0, 3).shape == (3, 240, 320, 3)
        with pytest.raises(robonet.FormatError, match="camera 0"):
            f.frames(0)


def test_resize_inside_decoder(samples):
    with robonet.open(samples[0]) as f:
        small = f.frames(0, 0, 4, size=(48, 64)).astype(float)
        full = f.frames(0, 0, 4).astype(float)
    assert small.shape == (4, 48, 64, 3)
    # Area filter: each output pixel is the mean of a 5x5 block of the input.
    block_means = full.reshape(4, 48, 5, 64, 5, 3).mean(axis=(2, 4))
    assert np.abs(small - block_means).mean() < 3.0


def _make(T=6, h=32, w=48, ncam=2, encoding="mp4", actions_rows=None, seed=0):
    rng = np.random.default_rng(seed)
    frames = [rng.integers(0, 255, (T, h, w, 3), dtype=np.uint8) for _ in range(ncam)]
    rows = T - 1 if actions_rows is None else actions_rows
    return robonet.Trajectory(
        images=frames,
        states=rng.normal(size=(T, 5)),
        actions=rng.normal(size=(rows, 4)),
        metadata={"robot": "test", "object_classes": ["toys", "cloth"], "contains_annotation": False},
        cam_encoding=encoding,
    )


def test_jpeg_cameras_round_trip(tmp_path):
    traj = _make(h=33, w=47, encoding="jpeg")  # JPEG allows odd sizes
    robonet.write(traj, tmp_path / "j.hdf5")
    with h5py.File(tmp_path / "j.hdf5") as h5:
        assert h5["env"].attrs["cam_encoding"] == "jpeg"
        assert "frame5" in h5["env/cam1_video"]
    with robonet.open(tmp_path / "j.hdf5") as f:
        assert f.cam_encoding == "jpeg" and f.n_frames(1) == 6
        clip = f.frames(1, 2, 4)
    assert clip.shape == (2, 33, 47, 3)
    back = robonet.read(tmp_path / "j.hdf5")
    # Random noise is JPEG's worst case; structure must still survive.
    corr = np.corrcoef(back.frames(0).ravel(), traj.frames(0).ravel())[0, 1]
    assert corr > 0.9


def test_missing_image_format_and_file_version_and_T_actions(tmp_path):
    path = tmp_path / "old.hdf5"
    robonet.write(_make(actions_rows=6), path)
    with h5py.File(path, "r+") as h5:
        del h5["env/cam0_video/frames"].attrs["image_format"]
        del h5["file_version"]
    with robonet.open(path) as f:
        assert f.image_format(0) == "RGB"
        assert f.file_version is None
        assert f.actions.shape == (6, 4)
    assert robonet.read(path).frames(0).shape == (6, 32, 48, 3)


def test_large_frames_read(tmp_path):
    traj = _make(T=3, h=512, w=640, ncam=1)
    robonet.write(traj, tmp_path / "big.hdf5")
    assert robonet.read(tmp_path / "big.hdf5").frames(0).shape == (3, 512, 640, 3)


def test_read_from_fsspec_url_and_file_object(samples):
    import fsspec

    data = samples[1].read_bytes()
    with fsspec.open("memory://robonet/w.hdf5", "wb") as f:
        f.write(data)
    traj = robonet.read("memory://robonet/w.hdf5")
    assert traj.metadata["robot"] == "widowx"
    with robonet.open(io.BytesIO(data)) as f:
        assert f.frames(2, 0, 2).shape == (2, 240, 320, 3)


def test_extra_arrays_survive(tmp_path):
    traj = _make()
    traj.extra["env/bbox_annotations"] = np.arange(6 * 2 * 1 * 2 * 2).reshape(6, 2, 1, 2, 2)
    robonet.write(traj, tmp_path / "a.hdf5")
    back = robonet.read(tmp_path / "a.hdf5")
    np.testing.assert_array_equal(back.extra["env/bbox_annotations"], traj.extra["env/bbox_annotations"])


def test_pyav_stream_is_h264_yuv420p(tmp_path):
    robonet.write(_make(), tmp_path / "v.hdf5")
    with robonet.open(tmp_path / "v.hdf5") as f:
        raw = f.video_bytes(0)
    with av.open(io.BytesIO(raw)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert stream.codec_context.pix_fmt == "yuv420p"
        assert float(stream.average_rate) == 10
