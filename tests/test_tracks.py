"""Pixel tracks from the simulator's annotations, and the training term that supervises them."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

pytest.importorskip("robonet.sim.env")  # sets MUJOCO_GL before MuJoCo loads

from robonet.catalog import Catalog  # noqa: E402
from robonet.data import RoboNetDataset  # noqa: E402
from robonet.data.config import LoaderConfig  # noqa: E402
from robonet.data.tracks import LOW_HEIGHT_M, POINTS, pixel_tracks, tool_footprints  # noqa: E402
from robonet.format.exceptions import FormatError  # noqa: E402
from robonet.format.hdf5 import TrajectoryFile  # noqa: E402
from robonet.models import build  # noqa: E402
from robonet.models.configs import get_config  # noqa: E402
from robonet.models.losses import track_loss  # noqa: E402
from robonet.models.pixel_maps import expected_pixels, point_maps  # noqa: E402


@pytest.fixture(scope="module")
def pushes(tmp_path_factory):
    from robonet.control.push_data import collect_push_data

    out = tmp_path_factory.mktemp("pushes")
    return out, collect_push_data(out, ["panda", "widowx"], 2, steps=8, workers=1, progress=False)


def test_object_track_lies_in_its_annotated_box(pushes):
    _, paths = pushes
    for path in paths:
        with TrajectoryFile(path) as f:
            tracks, valid = pixel_tracks(f, (48, 64))
            native = f.frame_shape(0)[:2]
            boxes = f.env_array("bbox_annotations")[:, 0, 0]  # (T, 2, 2) [[r0, c0], [r1, c1]], recorded size
            seen = f.env_array("object_visible")[:, 0, 0]
        assert tracks.shape == (9, 1, POINTS, 2) and valid[:, 0, 0].all() and not valid[:, 0, 2:].any()
        np.testing.assert_array_equal(valid[:, 0, 1], seen)  # in view, tracked where not hidden
        scale = np.array([48 / native[0], 64 / native[1]])
        lo = boxes[:, 0] * scale - 0.5  # at 48x64
        hi = (boxes[:, 1] + 1) * scale - 0.5
        obj, lo, hi = tracks[seen, 0, 1], lo[seen], hi[seen]
        assert np.all(obj >= lo - 0.5) and np.all(obj <= hi + 0.5), (path, obj, lo, hi)


def test_an_object_hidden_behind_the_arm_is_not_tracked(pushes, tmp_path):
    _, paths = pushes
    with TrajectoryFile(paths[0]) as f:
        before = pixel_tracks(f, (48, 64))[1]
    t = int(np.flatnonzero(before[:, 0, 1])[0])  # a frame where the object is tracked
    hidden = tmp_path / "push_hidden.hdf5"
    shutil.copyfile(paths[0], hidden)
    with h5py.File(hidden, "a") as f:
        seen = f["env/object_visible"][()]
        seen[t, 0, 0] = False  # the arm in front of the object
        f["env/object_visible"][...] = seen
    with TrajectoryFile(hidden) as f:
        valid = pixel_tracks(f, (48, 64))[1]
    assert not valid[t, 0, 1]
    np.testing.assert_array_equal(np.delete(valid, t, axis=0), np.delete(before, t, axis=0))


def test_files_without_annotations_are_untracked(samples):
    with TrajectoryFile(samples[0]) as f:
        assert pixel_tracks(f, (48, 64)) is None and tool_footprints(f, (48, 64)) is None
    data = RoboNetDataset(Catalog.build(samples[0].parent, progress=False),
                          LoaderConfig(load_T=5, tracks=True, tool_points=True))
    with pytest.warns(UserWarning, match="no usable camera matrices or tool pose.*zero tool points"):
        item = data[0]
    assert item["tracks"].shape == (5, 1, POINTS, 2) and not item["track_valid"].any()
    assert item["tool_points"].shape == (5, 1, 3) and not item["tool_points"].any()


def test_malformed_annotations_name_the_file_and_keep_its_clips(pushes, tmp_path):
    _, paths = pushes
    bad = tmp_path / "bad" / "push_bad.hdf5"
    bad.parent.mkdir()
    shutil.copyfile(paths[0], bad)
    with h5py.File(bad, "a") as f:
        del f["env/camera_matrices"]
        f["env/camera_matrices"] = np.zeros((10**6, 1, 3, 4), np.float32)[:1]  # wrong length
    with TrajectoryFile(bad) as f, pytest.raises(FormatError, match="push_bad.hdf5.*camera_matrices"):
        pixel_tracks(f, (48, 64))
    data = RoboNetDataset(Catalog.build(bad.parent, progress=False),
                          LoaderConfig(load_T=5, tracks=True, tool_points=True))
    with pytest.warns(UserWarning, match="push_bad.hdf5.*no tracks"), \
            pytest.warns(UserWarning, match="push_bad.hdf5.*no tool points"):
        item = data[0]
    assert item["images"].shape[0] == 5 and not item["track_valid"].any() and not item["tool_points"].any()


def test_dataset_clips_carry_their_tracks(pushes):
    out, paths = pushes
    data = RoboNetDataset(Catalog.build(out, progress=False), LoaderConfig(load_T=5, tracks=True))
    item = data[0]
    with TrajectoryFile(out / item["file"]) as f:
        tracks, valid = pixel_tracks(f, (48, 64))
    start = item["start"]
    np.testing.assert_array_equal(item["tracks"].numpy(), tracks[start : start + 5])
    np.testing.assert_array_equal(item["track_valid"].numpy(), valid[start : start + 5])


def test_track_loss_moves_the_flow_heads_toward_the_true_motion():
    torch.manual_seed(0)
    model = build(get_config("tiny").replace(image_size=(24, 32)))
    frames, actions = torch.rand(2, 4, 3, 24, 32), torch.randn(2, 3, 4) * 0.03
    start = torch.tensor([[[10.3, 12.6]], [[8.2, 20.4]]])
    target = start[:, None] + torch.tensor([0.8, -0.6]) * torch.arange(1, 3).view(1, 2, 1, 1)
    valid = torch.ones(2, 2, 1, dtype=torch.bool)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(30):
        out = model(frames, actions, pixel_maps=point_maps(start, (24, 32)))
        loss = track_loss(out.maps, target, valid)
        losses.append(loss.item())
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert losses[0] > 0.9 * float((target - start[:, None]).norm(dim=-1).mean())  # starts at copy-last
    assert losses[-1] < 0.5 * losses[0], losses
    moved = expected_pixels(out.maps[:, -1].detach()) - start
    assert torch.all((moved * torch.tensor([0.8, -0.6])).sum(-1) > 0)  # in the true direction


def test_track_loss_weighs_points_against_each_other():
    maps = point_maps(torch.tensor([[[5.0, 5.0], [10.0, 10.0]]]), (24, 32))[:, None]  # (1, 1, 2, H, W)
    tracks = torch.tensor([[[[5.0, 8.0], [10.0, 11.0]]]])  # the tool 3 px off, the object 1 px off
    valid = torch.ones(1, 1, 2, dtype=torch.bool)
    assert track_loss(maps, tracks, valid).item() == pytest.approx(2.0, abs=0.01)
    assert track_loss(maps, tracks, valid, torch.tensor([1.0, 3.0])).item() == pytest.approx(1.5, abs=0.01)
    assert track_loss(maps, tracks, valid, torch.tensor([1.0, 0.0])).item() == pytest.approx(3.0, abs=0.01)
    assert track_loss(maps, tracks, torch.zeros_like(valid)).item() == 0.0


def test_objects_that_moved_in_the_clip_weigh_more():
    from robonet.train import TrainConfig
    from robonet.train.video_task import Tracked

    start = torch.tensor([[[5.0, 5.0], [10.0, 10.0], [20.0, 20.0]]] * 2)  # (B=2, M=3: tool, two objects)
    future = start[:, None].repeat(1, 4, 1, 1)
    future[0, 2:, 1] += torch.tensor([3.0, 0.0])  # clip 0: the first object pushed 3 px
    future[1, :, 0] += 5.0  # clip 1: only the tool moves
    valid = torch.ones(2, 4, 3, dtype=torch.bool)
    valid[1, 3, 2] = False
    future[1, 3, 2] += 9.0  # a jump where the point is not in view does not count as motion
    cfg = TrainConfig(track_weight=0.05, object_track_weight=2.0, moved_track_weight=4.0)
    weights = Tracked(start, future, valid).weights(cfg)
    assert weights.shape == (2, 1, 3)
    assert weights[:, 0].tolist() == [[1.0, 8.0, 2.0], [1.0, 2.0, 2.0]]
    maps = point_maps(start, (32, 32))[:, None].repeat(1, 4, 1, 1, 1)  # copy-last
    plain = track_loss(maps, future, valid, torch.tensor([1.0, 2.0, 2.0]))
    assert track_loss(maps, future, valid, weights) > plain  # the moved object's error counts 4x

def test_maps_own_masks_start_as_the_frames_and_learn_only_from_tracks():
    from robonet.models.loading import with_map_heads

    torch.manual_seed(0)
    old = build(get_config("tiny").replace(image_size=(24, 32), map_masks=False))
    new = with_map_heads(old)
    frames, actions = torch.rand(2, 4, 3, 24, 32), torch.randn(2, 3, 4) * 0.03
    start = torch.tensor([[[10.3, 12.6]], [[8.2, 20.4]]])
    a = old(frames, actions, pixel_maps=point_maps(start, (24, 32)))
    b = new(frames, actions, pixel_maps=point_maps(start, (24, 32)))
    # The frames are the same; the maps nearly so (their masks leave out the generated image,
    # whose share of each map pixel the renormalisation had spread back anyway).
    assert torch.equal(a.frames, b.frames)
    torch.testing.assert_close(b.maps, a.maps, atol=1e-3, rtol=0)
    b.frames.abs().mean().backward(retain_graph=True)
    assert new.map_mask_head.weight.grad is None or not new.map_mask_head.weight.grad.any()
    track_loss(b.maps, start[:, None].expand(2, 2, 1, 2) + 1.0, torch.ones(2, 2, 1, dtype=torch.bool)).backward()
    assert new.map_mask_head.weight.grad.abs().sum() > 0


def test_tool_footprints_follow_the_command_and_say_how_low_the_tool_is(pushes, tmp_path):
    """The footprint is the commanded tool's spot on the table at its lowest reach, and its
    lowness falls with the commanded height: on a copy whose tool is moved onto its command
    and down to that reach, the footprint is where the camera sees the tool."""
    out, paths = pushes
    for path in paths:
        with TrajectoryFile(path) as f:
            points, seen = tool_footprints(f, (48, 64)), pixel_tracks(f, (48, 64))[0][:, 0, 0]
            tool, actions = f.env_array("eef_pose"), f.actions
            low, frames = f.env_array("low_bound")[0, :3], f.T
        assert points.shape == (frames, 1, 3) and points.dtype == np.float32
        commanded = tool[0, :3] + np.concatenate([np.zeros((1, 3)), np.cumsum(actions[:, :3], axis=0)])
        np.testing.assert_allclose(points[:, 0, 2], np.exp(-(commanded[:, 2] - low[2]) / LOW_HEIGHT_M), rtol=1e-4)
        lowered = tmp_path / Path(path).name
        shutil.copyfile(path, lowered)
        with h5py.File(lowered, "a") as h:
            h["env/eef_pose"][:, :3] = np.concatenate([commanded[:, :2], np.full((frames, 1), low[2])], axis=1)
            flat = h["policy/actions"][()]
            flat[:, 2] = 0.0
            h["policy/actions"][...] = flat
        with TrajectoryFile(lowered) as f:
            down, tracks = tool_footprints(f, (48, 64)), pixel_tracks(f, (48, 64))[0]
        np.testing.assert_allclose(down[:, 0, :2], tracks[:, 0, 0], atol=1e-3)
        np.testing.assert_allclose(down[:, 0, 2], 1.0)
        # Raised, the tool is drawn elsewhere than the spot it would touch.
        assert np.abs(points[:, 0, :2] - seen).max() > 0.5
    data = RoboNetDataset(Catalog.build(out, progress=False), LoaderConfig(load_T=5, tool_points=True))
    item = data[0]
    with TrajectoryFile(out / item["file"]) as f:
        np.testing.assert_array_equal(item["tool_points"].numpy(), tool_footprints(f, (48, 64))[item["start"]:][:5])


def test_a_run_with_tool_points_learns_from_them_and_keeps_them(pushes, tmp_path):
    """Fine-tuned with ``tool_points``, a model gains the footprint inputs at zero weight and
    training moves them (the footprints reached it); the setting is fixed for the run and
    for the checkpoints that follow."""
    from robonet.errors import RoboNetError
    from robonet.train import TrainConfig, checkpoint, train

    out, _ = pushes
    settings = dict(data=str(out), model="tiny", steps=3, batch_size=2, load_T=5, val_every=100, val_batches=1,
                    checkpoint_every=100, gif_every=100)
    base = train(TrainConfig(out=str(tmp_path / "base"), **settings))
    tuned = train(TrainConfig(out=str(tmp_path / "tuned"), tool_points=True, **settings), init_from=str(base))
    model, state = checkpoint.load_model(tuned)
    assert model.config.tool_points and state["train_config"]["tool_points"]
    assert float(model.enc_convs[0].weight.detach()[:, 3:5].abs().max()) > 0
    with pytest.raises(RoboNetError, match="tool_points"):
        train(TrainConfig(out=str(tmp_path / "tuned"), **{**settings, "steps": 6}))
    with pytest.raises(RoboNetError, match="reads tool points; the run needs --tool-points"):
        train(TrainConfig(out=str(tmp_path / "back"), **settings), init_from=str(tuned))
